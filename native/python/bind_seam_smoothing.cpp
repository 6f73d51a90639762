// Python bindings of the seam-smoothing stage: SeamSmoothingOptions, SeamSmoothingResult,
// smooth_seam.
#include "bindings.h"
#include "head_recon/seam_smoothing.h"

HEAD_RECON_BINDINGS(seam_smoothing, 1) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;

  Struct<SeamSmoothingOptions>(m, "SeamSmoothingOptions", "Options of smooth_seam.")
      .field("rings", &SeamSmoothingOptions::rings,
             "Rings of un-refined vertices around the border relaxed by neighbour averaging "
             "(>= 0).")
      .field("iterations", &SeamSmoothingOptions::iterations,
             "Averaging passes per ring (>= 0); rings are relaxed in order, ring 1 first.")
      .field("max_centres", &SeamSmoothingOptions::max_centres,
             "Most border vertices used as RBF centres (>= 4). A longer border is subsampled "
             "evenly in space (farthest-point order from its first vertex) so the dense "
             "(#centres + 4) square system stays small.")
      .field("rbf", &SeamSmoothingOptions::rbf, "Kernel options (RbfOptions) of the RBF field.")
      .field("followers", &SeamSmoothingOptions::followers,
             "Empty (every un-refined vertex follows), or #V values 0/1: only the un-refined "
             "vertices marked 1 follow the field and are relaxed in rings; the others stay as in "
             "V_after and are not evaluated.");

  Struct<SeamSmoothingResult>(m, "SeamSmoothingResult", "Result of smooth_seam.")
      .field("V", &SeamSmoothingResult::V, "#V by 3 smoothed positions.")
      .field("border", &SeamSmoothingResult::border,
             "Ids of the border vertices (refined, with an un-refined neighbour), ascending.")
      .field("ring", &SeamSmoothingResult::ring,
             "#V: 0 on the border, r >= 1 on the r-th ring of un-refined vertices, -1 elsewhere.");

  m.def("smooth_seam", &smooth_seam, py::arg("F"), py::arg("V_before"), py::arg("V_after"),
        py::arg("refined"), python::options_arg<SeamSmoothingOptions>(),
        python::Release(),
        "Smooths the seam between the refined and un-refined parts of a mesh after the fine fit\n"
        "(thesis 3.8): an RBF field fitted to the border's displacements V_after - V_before\n"
        "moves the un-refined vertices, then `rings` rings around the border are set to their\n"
        "neighbours' average. F is #F by 3 or 4 (-1 pads triangles), V_before/V_after #V by 3,\n"
        "refined #V of 0/1. Refined vertices (and un-refined ones options.followers leaves out)\n"
        "keep V_after exactly. Returns a SeamSmoothingResult. Raises InvalidInput for bad\n"
        "shapes, NaN/Inf, bad indices or masks, options out of range, no refined vertex, no\n"
        "border or a border the RBF cannot use; SolverError as RbfDeformer.fit.");
}
