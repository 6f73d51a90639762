// Python bindings of the hole-filling stage: fill_holes, boundary_loops.
#include <utility>

#include "bindings.h"
#include "head_recon/fill_holes.h"

HEAD_RECON_BINDINGS(fill_holes) {
  namespace py = pybind11;
  using namespace head_recon;

  m.def(
      "fill_holes",
      [](const Mesh& mesh, Eigen::Index max_hole_edges, bool fair, int refine,
         bool keep_longest_loop_open) {
        FillHolesOptions options;
        options.max_hole_edges = max_hole_edges;
        options.fair = fair;
        options.refine = refine;
        options.keep_longest_loop_open = keep_longest_loop_open;
        auto result = python::without_gil([&] { return fill_holes(mesh, options); });
        py::list filled;
        for (const FilledHole& hole : result.filled) {
          py::dict entry;
          entry["boundary_edges"] = hole.boundary_edges;
          entry["added_vertices"] = hole.added_vertices;
          entry["added_triangles"] = hole.added_triangles;
          entry["area"] = hole.area;
          filled.append(entry);
        }
        return py::make_tuple(std::move(result.mesh), filled);
      },
      py::arg("mesh"), py::arg("max_hole_edges") = 200, py::arg("fair") = true,
      py::arg("refine") = 1, py::arg("keep_longest_loop_open") = true,
      "Close the small holes of a triangle or quad-dominant mesh: loops of at most\n"
      "max_hole_edges edges, except the longest loop (the scan's outer border) unless\n"
      "keep_longest_loop_open is False. Original vertices and faces are kept in order; new\n"
      "ones are appended. Returns (mesh, list of dicts with boundary_edges, added_vertices,\n"
      "added_triangles, area). Raises InvalidInput for an invalid mesh or options.");

  m.def("boundary_loops", &boundary_loops, py::arg("mesh"),
        "Boundary loops of a mesh, each a list of vertex indices in face order.");
}
