// Python bindings of the hole-filling stage: FillHolesOptions, FilledHole, FillHolesResult,
// fill_holes, boundary_loops.
#include "bindings.h"
#include "head_recon/fill_holes.h"

HEAD_RECON_BINDINGS(fill_holes, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  Struct<FillHolesOptions>(m, "FillHolesOptions", "Options of fill_holes.")
      .field("max_hole_edges", &FillHolesOptions::max_hole_edges,
             "Boundary loops with more edges than this are left open (the scan's outer border). "
             "In [3, 1000]: the triangulation costs time cubic and memory quadratic in the edges.")
      .field("keep_longest_loop_open", &FillHolesOptions::keep_longest_loop_open,
             "Leave the longest boundary loop open whatever its size: the outer border of a "
             "front-only scan. Set False for a closed scan with holes.")
      .field("fair", &FillHolesOptions::fair,
             "Move the new vertices so the patch continues the surrounding surface smoothly "
             "(bi-Laplacian fairing with the hole's border and the ring around it fixed).")
      .field("refine", &FillHolesOptions::refine,
             "0: only the triangulation of the border (no new vertices); k >= 1: new vertices "
             "until the patch's edges are about 1/k of the surrounding edge length.");

  Struct<FilledHole>(m, "FilledHole", "One hole fill_holes closed.")
      .field("boundary_edges", &FilledHole::boundary_edges, "edges of the loop that was closed")
      .field("added_vertices", &FilledHole::added_vertices, "vertices added")
      .field("added_triangles", &FilledHole::added_triangles, "triangles added")
      .field("area", &FilledHole::area, "area of the patch, in the scan's units squared");

  Struct<FillHolesResult>(m, "FillHolesResult", "Result of fill_holes.")
      .field("mesh", &FillHolesResult::mesh,
             "The input with patches added: original vertices and faces unchanged and in order, "
             "new vertices appended to V (and to N, C when present), new triangles appended to F "
             "(padded with -1 when F has 4 columns) and, when the input has UVs, to UV and FUV.")
      .field("filled", &FillHolesResult::filled, "one FilledHole per closed hole")
      .field("loops_left_open", &FillHolesResult::loops_left_open,
             "the outer border, loops too long, non-manifold loops");

  m.def("fill_holes", &fill_holes, py::arg("mesh"), python::options_arg<FillHolesOptions>(),
        Release(),
        "Closes the small holes of a triangle or quad-dominant mesh; returns a FillHolesResult.\n"
        "Each boundary loop of at most max_hole_edges edges (except the longest one when\n"
        "keep_longest_loop_open) is triangulated by a minimum-weight triangulation, refined to\n"
        "the surrounding edge length and faired. Loops through a vertex on more than one loop\n"
        "are left open. Raises InvalidInput if the mesh is invalid, has no faces, or options\n"
        "are out of range; SolverError if a fairing solve fails.");

  m.def("boundary_loops", &boundary_loops, py::arg("mesh"), Release(),
        "Boundary loops of a triangle or quad-dominant mesh: each a list of vertex indices in\n"
        "the order of its faces' edges. Raises InvalidInput as fill_holes does.");
}
