// Python bindings of the seam-smoothing stage: SeamSmoothingOptions, SeamSmoothingResult,
// smooth_seam.
#include <optional>

#include "bindings.h"
#include "head_recon/seam_smoothing.h"

HEAD_RECON_BINDINGS(seam_smoothing) {
  namespace py = pybind11;
  using namespace head_recon;

  py::class_<SeamSmoothingOptions>(m, "SeamSmoothingOptions", "Options of smooth_seam.")
      .def(py::init<>())
      .def_readwrite("rings", &SeamSmoothingOptions::rings,
                     "rings of un-refined vertices relaxed by neighbour averaging (>= 0)")
      .def_readwrite("iterations", &SeamSmoothingOptions::iterations,
                     "averaging passes per ring (>= 0)")
      .def_readwrite("max_centres", &SeamSmoothingOptions::max_centres,
                     "most border vertices used as RBF centres (>= 4); longer borders are "
                     "subsampled evenly in space")
      .def_readwrite("rbf", &SeamSmoothingOptions::rbf, "RbfOptions of the border field")
      .def_readwrite("followers", &SeamSmoothingOptions::followers,
                     "empty (every un-refined vertex follows), or #V of 0/1: only the "
                     "un-refined vertices marked 1 follow the field and the rings");

  py::class_<SeamSmoothingResult>(m, "SeamSmoothingResult", "Result of smooth_seam.")
      .def_readonly("V", &SeamSmoothingResult::V, "#V by 3 smoothed positions")
      .def_readonly("border", &SeamSmoothingResult::border,
                    "ids of the border vertices (refined with an un-refined neighbour)")
      .def_readonly("ring", &SeamSmoothingResult::ring,
                    "per vertex: 0 border, r >= 1 r-th un-refined ring, -1 elsewhere");

  m.def(
      "smooth_seam",
      [](const Eigen::MatrixXi& F, const Eigen::MatrixXd& V_before, const Eigen::MatrixXd& V_after,
         const Eigen::VectorXi& refined, int rings, int iterations, Eigen::Index max_centres,
         const RbfOptions& rbf, std::optional<Eigen::VectorXi> followers) {
        SeamSmoothingOptions options;
        options.rings = rings;
        options.iterations = iterations;
        options.max_centres = max_centres;
        options.rbf = rbf;
        if (followers) options.followers = *followers;
        return smooth_seam(F, V_before, V_after, refined, options);
      },
      py::arg("F"), py::arg("V_before"), py::arg("V_after"), py::arg("refined"),
      py::arg("rings") = 2, py::arg("iterations") = 1, py::arg("max_centres") = 2000,
      py::arg("rbf") = RbfOptions{}, py::arg("followers") = py::none(), py::call_guard<py::gil_scoped_release>(),
      "Smooth the seam after the fine fit: an RBF field from the border's displacements\n"
      "(V_after - V_before on refined vertices next to un-refined ones) moves the un-refined\n"
      "vertices, then `rings` rings around the border are set to their neighbours' average.\n"
      "F is #F by 3 or 4 (-1 pads triangles), V_before/V_after #V by 3, refined #V of 0/1.\n"
      "Refined vertices keep V_after exactly; with followers (#V of 0/1) only the un-refined\n"
      "vertices marked 1 move, the others keep V_after too. Raises InvalidInput for bad input, an empty\n"
      "mask, no border or a coplanar border.");
}
