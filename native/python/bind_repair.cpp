// Python bindings of the repair stage: triangles_intersect, self_intersections, flipped_faces,
// degenerate_faces, RepairOptions, RepairResult, repair. Thresholds defaulted in the header
// are bound as overloads without them, so the defaults stay there.
#include <utility>
#include <vector>

#include "bindings.h"
#include "head_recon/repair.h"
#include "head_recon/self_intersections.h"
#include "head_recon/triangle_intersection.h"

HEAD_RECON_BINDINGS(repair, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  m.def("triangles_intersect", &triangles_intersect, py::arg("a0"), py::arg("a1"), py::arg("a2"),
        py::arg("b0"), py::arg("b1"), py::arg("b2"),
        "True if the closed triangles (a0, a1, a2) and (b0, b1, b2) share at least one point\n"
        "(touching counts). Degenerate triangles are treated as coplanar with anything through\n"
        "their line.");

  m.def(
      "self_intersections",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
        const std::vector<std::pair<int, int>> pairs = self_intersections(V, F);
        Eigen::MatrixXi result(static_cast<Eigen::Index>(pairs.size()), 2);
        for (std::size_t k = 0; k < pairs.size(); ++k)
          result.row(static_cast<Eigen::Index>(k)) << pairs[k].first, pairs[k].second;
        return result;
      },
      py::arg("V"), py::arg("F"), Release(),
      "Self-intersecting face pairs of a mesh (V #V by 3, F #F by 3 or 4 with -1 padding), as a\n"
      "#P by 2 int32 array of face ids (f < g, sorted). Faces sharing an edge are never\n"
      "reported; faces sharing one vertex only if they meet beyond it; triangles of one face\n"
      "are never paired. Raises InvalidInput for an invalid mesh; SolverError if Embree fails.");

  m.def(
      "flipped_faces",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F) {
        return flipped_faces(V, V_reference, F);
      },
      py::arg("V"), py::arg("V_reference"), py::arg("F"), Release(),
      "Ids (ascending) of the faces whose unit normal turned by more than acos(min_cos)\n"
      "between V_reference and V (without min_cos: the header's, more than 90 degrees).\n"
      "Zero-area faces are not reported. Raises InvalidInput for invalid meshes, mismatched\n"
      "vertex counts or min_cos outside [-1, 1].");
  m.def("flipped_faces", &flipped_faces, py::arg("V"), py::arg("V_reference"), py::arg("F"),
        py::arg("min_cos"), Release(), "As above, with min_cos given.");

  m.def(
      "degenerate_faces",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) { return degenerate_faces(V, F); },
      py::arg("V"), py::arg("F"), Release(),
      "Ids (ascending) of the degenerate faces: zero area, area below min_area_ratio times the\n"
      "mean face area, or a corner angle below min_angle radians (the header's thresholds\n"
      "unless given). Raises InvalidInput for an invalid mesh or negative or non-finite\n"
      "thresholds.");
  m.def(
      "degenerate_faces",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double min_area_ratio) {
        return degenerate_faces(V, F, min_area_ratio);
      },
      py::arg("V"), py::arg("F"), py::arg("min_area_ratio"), Release(),
      "As above, with min_area_ratio given.");
  m.def("degenerate_faces", &degenerate_faces, py::arg("V"), py::arg("F"),
        py::arg("min_area_ratio"), py::arg("min_angle"), Release(),
        "As above, with both thresholds given.");

  Struct<RepairOptions>(m, "RepairOptions", "Options of repair.")
      .field("max_iterations", &RepairOptions::max_iterations,
             "Most smoothing-and-re-detection rounds (>= 0).")
      .field("rings", &RepairOptions::rings,
             "Rings of neighbours around the offending faces' vertices that move with them (>= 0).")
      .field("max_extra_rings", &RepairOptions::max_extra_rings,
             "Rings the whole region may grow by, one a round that did not lessen the faults "
             "(>= 0).")
      .field("step", &RepairOptions::step,
             "Fraction (in (0, 1]) of the way each round moves the region's displacement towards "
             "its smooth (least bi-Laplacian) field.")
      .field("min_cos", &RepairOptions::min_cos,
             "A face counts as flipped when the cosine between its normal and V_reference's is below "
             "this (in [-1, 1); 0: turned by more than 90 degrees).")
      .field("locked", &RepairOptions::locked,
             "Empty, or #V of 0/1: 1 = never move (e.g. the mouth-slit contour vertices, so the "
             "mouth stays open).")
      .field("intersections", &RepairOptions::intersections,
             "None, or the self-intersecting (f, g) pairs of V when the caller knows them "
             "already (a previous repair's intersecting_pairs, for the V it returned), so the "
             "whole mesh is not searched again; they must be what self_intersections(V, F) "
             "returns.");

  Struct<RepairResult>(m, "RepairResult", "Result of repair.")
      .field("V", &RepairResult::V,
             "#V by 3 repaired positions; F and the vertex order are unchanged")
      .field("intersections_before", &RepairResult::intersections_before,
             "self-intersecting face pairs of the input")
      .field("intersections_after", &RepairResult::intersections_after, "... of the result")
      .field("intersecting_pairs", &RepairResult::intersecting_pairs,
             "The result's self-intersecting (f, g) pairs, as self_intersections of the result "
             "returns.")
      .field("flipped_before", &RepairResult::flipped_before,
             "faces flipped relative to V_reference")
      .field("flipped_after", &RepairResult::flipped_after, "... after the repair")
      .field("degenerate_before", &RepairResult::degenerate_before,
             "degenerate faces (default thresholds)")
      .field("degenerate_after", &RepairResult::degenerate_after, "... after the repair")
      .field("iterations", &RepairResult::iterations, "smoothing rounds run (0 for a clean input)")
      .field("moved_vertices", &RepairResult::moved_vertices, "vertices whose position changed");

  Struct<ReleaseOptions>(m, "ReleaseOptions", "Options of repair_releasing_locks.")
      .field("rounds", &ReleaseOptions::rounds,
             "Rounds of releasing locks (>= 0; 0 leaves every lock in place).")
      .field("rings", &ReleaseOptions::rings,
             "Round k (from 0) releases the locked vertices within rings * (k + 1) rings of the "
             "faulty faces' corners (>= 1).")
      .field("blend_steps", &ReleaseOptions::blend_steps,
             "Bisection steps of the blend back towards the held positions (>= 0).")
      .field("last", &ReleaseOptions::last,
             "Empty, or #V of 0/1: 1 = a lock released only in the second half of the rounds, "
             "so that the other locks around a fault give way first.")
      .field("pin_rings", &ReleaseOptions::pin_rings,
             "After the blend back, each `last` vertex still away from its locked position is pulled "
             "towards it with this many rings around it, as far as its faces stay as clean (>= 0; 0: not at all).");

  m.def("repair_releasing_locks", &repair_releasing_locks, py::arg("V"), py::arg("V_reference"),
        py::arg("F"), python::options_arg<RepairOptions>(), py::arg_v("release", ReleaseOptions{}, "ReleaseOptions()"),
        Release(),
        "The repair of faults that locked vertices hold in place: the locks near V's remaining\n"
        "self-intersections and flipped faces are released, a wider neighbourhood each round,\n"
        "and repair run again (a round kept only when it leaves fewer faults); then every patch\n"
        "the released repair moved is blended back towards V as far as its faces stay as clean.\n"
        "Returns a RepairResult whose _before counts are V's. Raises InvalidInput as repair does\n"
        "and for release options out of range.");

  m.def("repair", &repair, py::arg("V"), py::arg("V_reference"), py::arg("F"),
        python::options_arg<RepairOptions>(), Release(),
        "Untangles self-intersections, faces flipped relative to V_reference and degenerate\n"
        "faces by moving vertices only: the displacement V - V_reference on a region around the\n"
        "offending faces is moved towards its smooth field each round, re-detecting after each\n"
        "and growing the region when stuck. Vertex count, order and F never change; locked\n"
        "vertices never move; a clean input is returned bit-exact. Returns a RepairResult.\n"
        "Raises InvalidInput for invalid meshes, mismatched vertex counts, options out of range\n"
        "or a bad locked mask; SolverError if Embree or the sparse solve fails.");
}
