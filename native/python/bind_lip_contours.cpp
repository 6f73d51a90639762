// Python bindings of the lip contour detection (thesis 3.6.1): LipContourOptions, LipContours,
// find_lip_contours.
#include "bindings.h"
#include "head_recon/lip_contours.h"

HEAD_RECON_BINDINGS(lip_contours, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;

  Struct<LipContourOptions>(
      m, "LipContourOptions",
      "Options of find_lip_contours. The search window is in cylindrical coordinates\n"
      "(u = atan2(x, z) in radians, v = y): only vertices with u in [u_min, u_max] and v in\n"
      "[v_min, v_max] are examined. The thesis bounds it with four feature points around the\n"
      "mouth (cheeks and jaw).")
      .field("u_min", &LipContourOptions::u_min, "window: smallest u (radians)")
      .field("u_max", &LipContourOptions::u_max, "window: largest u (radians)")
      .field("v_min", &LipContourOptions::v_min, "window: smallest v (= y)")
      .field("v_max", &LipContourOptions::v_max, "window: largest v (= y)")
      .field("probe_fraction", &LipContourOptions::probe_fraction,
             "Probe offset along v, as a fraction of the median edge length of the window's "
             "vertices. The probes X1 = (u, v - eps) and X2 = (u, v + eps) are tested against the "
             "triangles around each vertex.")
      .field("require_visible", &LipContourOptions::require_visible,
             "Only vertices seen from outside count: a ray from the vertex outwards (away from "
             "the y axis) must leave the mesh without hitting it. This keeps the mouth bag out.");

  Struct<LipContours>(m, "LipContours", "Result of find_lip_contours.")
      .field("upper", &LipContours::upper, "vertex ids on the upper lip's lower edge, sorted by x")
      .field("lower", &LipContours::lower, "vertex ids on the lower lip's upper edge, sorted by x");

  m.def("find_lip_contours", &find_lip_contours, py::arg("V"), py::arg("F"),
        python::options_arg<LipContourOptions>(), python::Release(),
        "Finds the lip contours (LipContours) of a mesh V (#V by 3, y up, face towards +z, the\n"
        "head's vertical axis on the y axis) with faces F (#F by 3, or #F by 4 with -1\n"
        "padding). A vertex is on the upper lip's contour when only the probe above it (X2)\n"
        "falls inside one of its triangles, and on the lower lip's when only the probe below it\n"
        "(X1) does. Raises InvalidInput for an invalid mesh or an empty window, and when either\n"
        "contour has fewer than 2 vertices (the mouth is closed or the window misses it).");
}
