// Python bindings of the repair stage: self_intersections, flipped_faces, degenerate_faces,
// triangles_intersect, RepairOptions, RepairResult, repair.
#include <utility>
#include <vector>

#include "bindings.h"
#include "head_recon/repair.h"
#include "head_recon/self_intersections.h"
#include "head_recon/triangle_intersection.h"

HEAD_RECON_BINDINGS(repair) {
  namespace py = pybind11;
  using namespace head_recon;

  m.def(
      "self_intersections",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
        const std::vector<std::pair<int, int>> pairs = self_intersections(V, F);
        Eigen::MatrixXi result(static_cast<Eigen::Index>(pairs.size()), 2);
        for (std::size_t k = 0; k < pairs.size(); ++k)
          result.row(static_cast<Eigen::Index>(k)) << pairs[k].first, pairs[k].second;
        return result;
      },
      py::arg("V"), py::arg("F"), py::call_guard<py::gil_scoped_release>(),
      "Self-intersecting face pairs of a mesh (V #V by 3, F #F by 3 or 4 with -1 padding),\n"
      "as a #P by 2 int32 array of face ids (f < g, sorted). Faces sharing an edge are never\n"
      "reported; faces sharing one vertex only if they meet beyond it. Raises InvalidInput\n"
      "for an invalid mesh.");

  m.def("flipped_faces", &flipped_faces, py::arg("V"), py::arg("V_reference"), py::arg("F"),
        py::arg("min_cos") = 0.0, py::call_guard<py::gil_scoped_release>(),
        "Ids of the faces whose unit normal in V has dot < min_cos with the same face's\n"
        "normal in V_reference (0: turned by more than 90 degrees). Zero-area faces are not\n"
        "reported. Raises InvalidInput for invalid meshes, mismatched vertex counts or\n"
        "min_cos outside [-1, 1].");

  m.def("degenerate_faces", &degenerate_faces, py::arg("V"), py::arg("F"),
        py::arg("min_area_ratio") = 1e-6, py::arg("min_angle") = 1e-4,
        py::call_guard<py::gil_scoped_release>(),
        "Ids of the faces with area below min_area_ratio times the mean face area or a\n"
        "corner angle below min_angle radians. Raises InvalidInput for an invalid mesh or\n"
        "negative thresholds.");

  m.def("triangles_intersect", &triangles_intersect, py::arg("a0"), py::arg("a1"), py::arg("a2"),
        py::arg("b0"), py::arg("b1"), py::arg("b2"),
        "True if the closed triangles (a0, a1, a2) and (b0, b1, b2) share a point.");

  py::class_<RepairOptions>(m, "RepairOptions", "Options of repair.")
      .def(py::init<>())
      .def_readwrite("max_iterations", &RepairOptions::max_iterations,
                     "most smoothing-and-re-detection rounds (>= 0)")
      .def_readwrite("rings", &RepairOptions::rings,
                     "rings of neighbours around the offending faces that move (>= 0)")
      .def_readwrite("step", &RepairOptions::step,
                     "fraction in (0, 1] of the way towards the harmonic displacement per round")
      .def_readwrite("locked", &RepairOptions::locked,
                     "empty, or #V of 0/1: 1 = never move (e.g. the mouth-slit contour)");

  py::class_<RepairResult>(m, "RepairResult", "Result of repair.")
      .def_readonly("V", &RepairResult::V, "#V by 3 repaired positions (F unchanged)")
      .def_readonly("intersections_before", &RepairResult::intersections_before)
      .def_readonly("intersections_after", &RepairResult::intersections_after)
      .def_readonly("flipped_before", &RepairResult::flipped_before)
      .def_readonly("flipped_after", &RepairResult::flipped_after)
      .def_readonly("degenerate_before", &RepairResult::degenerate_before)
      .def_readonly("degenerate_after", &RepairResult::degenerate_after)
      .def_readonly("iterations", &RepairResult::iterations, "smoothing rounds run")
      .def_readonly("moved_vertices", &RepairResult::moved_vertices,
                    "vertices whose position changed")
      .def_readonly("intersecting_pairs", &RepairResult::intersecting_pairs,
                    "the result's self-intersecting (f, g) face pairs, as self_intersections");

  m.def(
      "repair",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F,
         int max_iterations, int rings, double step, const Eigen::VectorXi& locked) {
        RepairOptions options;
        options.max_iterations = max_iterations;
        options.rings = rings;
        options.step = step;
        options.locked = locked;
        return repair(V, V_reference, F, options);
      },
      py::arg("V"), py::arg("V_reference"), py::arg("F"), py::arg("max_iterations") = 50,
      py::arg("rings") = 2, py::arg("step") = 0.5, py::arg("locked") = Eigen::VectorXi(),
      py::call_guard<py::gil_scoped_release>(),
      "Untangle self-intersections, faces flipped relative to V_reference and degenerate\n"
      "faces by moving vertices only: the displacement V - V_reference of the offending\n"
      "faces' vertices and `rings` rings around them is moved by `step` towards its\n"
      "neighbour-average (harmonic) field each round, re-detecting after each, growing the\n"
      "region when stuck. Vertex count, order and F never change; locked (#V of 0/1)\n"
      "vertices never move. Returns a RepairResult. Raises InvalidInput for bad input.");
}
