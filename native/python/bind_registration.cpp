// Python bindings of the registration stage: Similarity, from_matrix, RegisterOptions,
// RegisterResult, register_similarity.
#include "bindings.h"
#include "head_recon/registration.h"

HEAD_RECON_BINDINGS(registration, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;

  Struct<Similarity> similarity(
      m, "Similarity",
      "A similarity transform x -> scale * rotation @ x + translation (no reflection).");
  similarity.field("scale", &Similarity::scale, "> 0")
      .field("rotation", &Similarity::rotation, "3 by 3, orthonormal, det +1")
      .field("translation", &Similarity::translation, "(3,)");
  similarity.cls()
      .def("matrix", &Similarity::matrix,
           "The 4 by 4 homogeneous matrix [scale * rotation, translation; 0 0 0 1].")
      .def("apply", &Similarity::apply, py::arg("points"),
           "Transforms #P by 3 points (one per row). Raises InvalidInput if points is not #P by 3.")
      .def("inverse", &Similarity::inverse,
           "The transform that undoes this one: inverse().apply(apply(p)) == p.");

  m.def("similarity_from_matrix", &from_matrix, py::arg("matrix"),
        "Decomposes a 4 by 4 homogeneous matrix into a Similarity. Raises InvalidInput if the\n"
        "matrix holds NaN/Inf, its last row is not (0, 0, 0, 1), or its upper 3 by 3 block is\n"
        "not a positive multiple of a rotation (shear, non-uniform scale, reflection).");

  Struct<RegisterOptions>(m, "RegisterOptions", "Options of register_similarity.")
      .field("allow_scale", &RegisterOptions::allow_scale,
             "Estimate a uniform scale; False gives a rigid transform (scale 1).")
      .field("collinear_tolerance", &RegisterOptions::collinear_tolerance,
             "Point sets whose second singular value (of the centred points) is below this "
             "fraction of the first are treated as collinear: the rotation about their line is "
             "undetermined.");

  Struct<RegisterResult>(m, "RegisterResult", "Result of register_similarity.")
      .field("transform", &RegisterResult::transform, "maps source points onto target points")
      .field("rms_residual", &RegisterResult::rms_residual,
             "sqrt(mean of residuals^2), in target units")
      .field("residuals", &RegisterResult::residuals,
             "#P distances |transform(source_i) - target_i|");

  m.def("register_similarity", &register_similarity, py::arg("source"), py::arg("target"),
        python::options_arg<RegisterOptions>(),
        "Least-squares similarity (Umeyama's method, never a reflection) mapping source points\n"
        "onto target points; row i of source corresponds to row i of target, both #P by 3.\n"
        "Returns a RegisterResult. Raises InvalidInput if the counts differ, #P < 3, either\n"
        "holds NaN/Inf or is not #P by 3, the source or target points all coincide, either set\n"
        "is collinear (see RegisterOptions.collinear_tolerance), or the estimated scale is not\n"
        "finite and > 0.");
}
