// Python bindings of mesh I/O and mesh topology: load_mesh, save_mesh, mesh_info.
#include <string>

#include "bindings.h"
#include "head_recon/io.h"
#include "head_recon/mesh_info.h"

HEAD_RECON_BINDINGS(io) {
  namespace py = pybind11;
  using namespace head_recon;
  using Release = py::call_guard<py::gil_scoped_release>;

  m.def(
      "load_mesh",
      [](const std::string& path, bool merge_stl_vertices) {
        LoadOptions options;
        options.merge_stl_vertices = merge_stl_vertices;
        return load_mesh(path, options);
      },
      py::arg("path"), py::arg("merge_stl_vertices") = true, Release(),
      "Read a mesh or point cloud from .obj, .ply, .stl, .off or .xyz (by extension).\n"
      "Triangles and quads are kept (F is #F by 3, or #F by 4 with -1 padding triangles);\n"
      "a file without faces gives a point cloud (F is 0 by 3). Raises InvalidInput (a\n"
      "ValueError) naming the file and the problem for a missing file, an unsupported\n"
      "extension, empty input, NaN/Inf, malformed numbers, bad face indices or truncation.");

  m.def(
      "save_mesh",
      [](const std::string& path, const Mesh& mesh, bool binary, bool single_precision) {
        SaveOptions options;
        options.binary = binary;
        options.single_precision = single_precision;
        save_mesh(path, mesh, options);
      },
      py::arg("path"), py::arg("mesh"), py::arg("binary") = true,
      py::arg("single_precision") = false, Release(),
      "Write a mesh or point cloud as .obj, .ply (binary little-endian unless binary=False;\n"
      "float64 unless single_precision=True), .off, .stl (binary) or .xyz. Text formats\n"
      "round-trip exactly. Raises InvalidInput for an invalid mesh, an unsupported\n"
      "extension, a point cloud saved as STL or a path that cannot be written.");

  m.def(
      "mesh_info",
      [](const Mesh& mesh) {
        auto info = python::without_gil([&] { return mesh_info(mesh); });
        py::dict d;
        d["n_vertices"] = info.n_vertices;
        d["n_faces"] = info.n_faces;
        d["n_triangles"] = info.n_triangles;
        d["n_quads"] = info.n_quads;
        d["n_edges"] = info.n_edges;
        d["bbox_min"] = py::make_tuple(info.bbox_min.x(), info.bbox_min.y(), info.bbox_min.z());
        d["bbox_max"] = py::make_tuple(info.bbox_max.x(), info.bbox_max.y(), info.bbox_max.z());
        d["boundary_edges"] = info.boundary_edges;
        d["boundary_loops"] = info.boundary_loops;
        d["non_manifold_edges"] = info.non_manifold_edges;
        d["non_manifold_vertices"] = info.non_manifold_vertices;
        d["isolated_vertices"] = info.isolated_vertices;
        d["degenerate_faces"] = info.degenerate_faces;
        d["components"] = info.components;
        d["euler_characteristic"] = info.euler_characteristic;
        d["is_point_cloud"] = info.is_point_cloud;
        return d;
      },
      py::arg("mesh"),
      "Counts and topology of a mesh as a dict: n_vertices, n_faces, n_triangles, n_quads,\n"
      "n_edges, bbox_min, bbox_max, boundary_edges, boundary_loops (connected components of\n"
      "boundary edges), non_manifold_edges (more than 2 faces), non_manifold_vertices,\n"
      "isolated_vertices, degenerate_faces, components, euler_characteristic (V - E + F),\n"
      "is_point_cloud. Raises InvalidInput for an invalid mesh.");
}
