// Python bindings of the feature-point stage (thesis 3.5): two_point_affine,
// derive_feature_points, BackprojectOptions, Backprojection, backproject, back_of_head_points,
// mirror_edit. proportion and mirror_x, defaulted in the header, are bound as overloads
// without them so the default stays there.
#include <string>
#include <vector>

#include "bindings.h"
#include "head_recon/feature_points.h"

HEAD_RECON_BINDINGS(feature_points, 1) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  m.def("two_point_affine", &two_point_affine, py::arg("p1"), py::arg("p2"), py::arg("q1"),
        py::arg("q2"),
        "The 4-parameter map of thesis eq. 3.2, x' = a x + b y + c, y' = -b x + a y + f (a\n"
        "rotation, uniform scale and translation of the plane), that takes p1 to q1 and p2 to\n"
        "q2. Returns (a, b, c, f). Raises InvalidInput if p1 == p2 or any input is not finite.");
  m.def("apply_two_point_affine", &apply_two_point_affine, py::arg("map"), py::arg("p"),
        "Applies the map (a, b, c, f) of two_point_affine to p.");
  m.def("derive_feature_points", &derive_feature_points, py::arg("template"), py::arg("key_points"),
        Release(),
        "All feature points (#points by 3, row i for template.points[i]) from the key points\n"
        "(Landmarks, generic space): each non-key point by its drivers' eq. 3.2 map in the\n"
        "front (x, y) and side (z, y) views; x from the front, z from the side, y the mean of\n"
        "both. Raises InvalidInput naming the missing key points, for a landmark name the\n"
        "template does not know, or for drivers that coincide in a view.");

  Struct<BackprojectOptions>(m, "BackprojectOptions", "Options of backproject.")
      .field("view_direction", &BackprojectOptions::view_direction,
             "Direction the view looks in; the front view looks towards -z (the face looks to +z).")
      .field("max_distance", &BackprojectOptions::max_distance,
             "A hit farther than this from the point (along the view line) counts as a miss.");

  Struct<Backprojection>(m, "Backprojection", "Result of backproject.")
      .field("points", &Backprojection::points, "#P by 3: the hits, or the input point on a miss")
      .field("hit", &Backprojection::hit, "#P bool");

  m.def("backproject", &backproject, py::arg("points"), py::arg("scan"),
        python::options_arg<BackprojectOptions>(), Release(),
        "Moves each point (#P by 3) onto the scan (a ScanSurface) along the view direction: a\n"
        "ray from in front of the scan's bounds through the point, whose first hit is the\n"
        "surface point seen at the point's place in the view. Points whose line misses the\n"
        "scan (or hits it farther than max_distance from the point) keep their position and\n"
        "have hit False. Returns a Backprojection. Raises InvalidInput if points is not #P by 3\n"
        "or holds NaN/Inf, the view direction is zero or not finite, or max_distance is\n"
        "negative or NaN.");

  const char* back_doc =
      "The virtual back-of-head points (#back points by 3, row i for template.back_points[i]),\n"
      "thesis 3.5, placed relative to the forehead reference of `points` (#points by 3,\n"
      "generic space, e.g. derive_feature_points' result) and scaled by 1 + proportion (s - 1),\n"
      "s the side-view distance ratio of the key points to the reference, given / template\n"
      "(proportion 1 is the thesis's rule, 0 keeps the generic's back shape; without it, the\n"
      "header's default). Raises InvalidInput for a wrong shape, NaN/Inf, a negative or\n"
      "non-finite proportion, a template without back points, or key points that all coincide\n"
      "with the reference in the side view.";
  m.def(
      "back_of_head_points",
      [](const HeadTemplate& t, const Eigen::MatrixXd& points) {
        return back_of_head_points(t, points);
      },
      py::arg("template"), py::arg("points"), back_doc);
  m.def("back_of_head_points", &back_of_head_points, py::arg("template"), py::arg("points"),
        py::arg("proportion"), "As above, with the proportion given.");

  const char* mirror_doc =
      "Symmetric editing (thesis 3.5): points (#points by 3, row i for template.points[i]) with\n"
      "the mirror partner of every edited point set to the edited point's reflection across\n"
      "the plane x = mirror_x (the header's default plane unless given). Midline points are\n"
      "left as they are.\n"
      "Raises InvalidInput for a wrong shape, NaN/Inf, an unknown name, or a point edited\n"
      "together with its partner.";
  m.def(
      "mirror_edit",
      [](const HeadTemplate& t, const Eigen::MatrixXd& points,
         const std::vector<std::string>& edited) { return mirror_edit(t, points, edited); },
      py::arg("template"), py::arg("points"), py::arg("edited"), mirror_doc);
  m.def("mirror_edit", &mirror_edit, py::arg("template"), py::arg("points"), py::arg("edited"),
        py::arg("mirror_x"), "As above, with the mirror plane x = mirror_x.");
}
