// Python bindings of the registration stage: Similarity, from_matrix, register_similarity.
#include <string>

#include "bindings.h"
#include "head_recon/registration.h"

HEAD_RECON_BINDINGS(registration) {
  namespace py = pybind11;
  using namespace head_recon;

  py::class_<Similarity>(m, "Similarity",
                         "x -> scale * rotation @ x + translation (no reflection).")
      .def(py::init<>())
      .def_readwrite("scale", &Similarity::scale, "uniform scale (> 0)")
      .def_readwrite("rotation", &Similarity::rotation, "3 by 3 rotation matrix (det +1)")
      .def_readwrite("translation", &Similarity::translation, "translation vector (3,)")
      .def("matrix", &Similarity::matrix, "The 4 by 4 homogeneous matrix.")
      .def("apply", &Similarity::apply, py::arg("points"),
           "Transform #P by 3 points (one per row).")
      .def("inverse", &Similarity::inverse, "The transform that undoes this one.")
      .def("__repr__", [](const Similarity& s) {
        return "<head_recon.Similarity scale " + std::to_string(s.scale) + ">";
      });

  m.def("similarity_from_matrix", &from_matrix, py::arg("matrix"),
        "Decompose a 4 by 4 matrix into a Similarity; raises InvalidInput if it is not one.");

  py::class_<RegisterResult>(m, "RegisterResult", "Result of register_similarity.")
      .def_readonly("transform", &RegisterResult::transform,
                    "Similarity mapping source onto target")
      .def_readonly("rms_residual", &RegisterResult::rms_residual,
                    "root mean square of the residuals, in target units")
      .def_readonly("residuals", &RegisterResult::residuals,
                    "per pair distance after the transform (#P,)");

  m.def(
      "register_similarity",
      [](const Eigen::MatrixXd& source, const Eigen::MatrixXd& target, bool allow_scale) {
        RegisterOptions options;
        options.allow_scale = allow_scale;
        return register_similarity(source, target, options);
      },
      py::arg("source"), py::arg("target"), py::arg("allow_scale") = true,
      "Least-squares similarity (Umeyama, no reflection) mapping source points (#P by 3) onto\n"
      "the corresponding target points (#P by 3). Raises InvalidInput for mismatched counts,\n"
      "fewer than 3 pairs, NaN/Inf, coincident or collinear points.");
}
