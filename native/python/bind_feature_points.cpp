// Python bindings of the feature-point stage (thesis 3.5): two_point_affine,
// derive_feature_points, backproject, back_of_head_points, mirror_edit.
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "head_recon/feature_points.h"

HEAD_RECON_BINDINGS(feature_points) {
  namespace py = pybind11;
  using namespace head_recon;
  using Release = py::call_guard<py::gil_scoped_release>;

  m.def("two_point_affine", &two_point_affine, py::arg("p1"), py::arg("p2"), py::arg("q1"),
        py::arg("q2"),
        "(a, b, c, f) of x' = a x + b y + c, y' = -b x + a y + f (thesis eq. 3.2) taking p1 to q1\n"
        "and p2 to q2. Raises InvalidInput if p1 == p2.");
  m.def("derive_feature_points", &derive_feature_points, py::arg("template"), py::arg("key_points"),
        Release(),
        "All feature points (#points by 3) from the key points (Landmarks, generic space): each\n"
        "non-key point by its drivers' eq. 3.2 map in the front (x, y) and side (z, y) views;\n"
        "x from the front, z from the side, y the mean of both.");
  m.def(
      "backproject",
      [](const Eigen::MatrixXd& points, const ScanSurface& scan,
         const Eigen::Vector3d& view_direction, double max_distance) {
        BackprojectOptions options;
        options.view_direction = view_direction;
        options.max_distance = max_distance;
        Backprojection r = backproject(points, scan, options);
        return std::make_pair(std::move(r.points), std::move(r.hit));  // converted with the GIL
      },
      py::arg("points"), py::arg("scan"), py::arg("view_direction") = Eigen::Vector3d(0, 0, -1),
      py::arg("max_distance") = std::numeric_limits<double>::infinity(), Release(),
      "Move points (#P by 3) onto the scan along the view direction (first surface seen from\n"
      "in front of the scan). Returns (points, hit); misses keep their position.");
  m.def("back_of_head_points", &back_of_head_points, py::arg("template"), py::arg("points"),
        py::arg("proportion") = 1.0,
        "The template's back-of-head points (#back by 3) placed relative to the forehead\n"
        "reference of `points` (#points by 3, generic space), scaled by 1 + proportion (s - 1),\n"
        "s the side-view distance ratio of the key points to the reference, given / template.");
  m.def("mirror_edit", &mirror_edit, py::arg("template"), py::arg("points"), py::arg("edited"),
        py::arg("mirror_x") = 0.0,
        "Points (#points by 3) with the mirror partner of every edited point set to its\n"
        "reflection across x = mirror_x (symmetric editing of the eyes).");
}
