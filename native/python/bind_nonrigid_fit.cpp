// Python bindings of the non-rigid closest-point fit: ScanBoundary, find_scan_boundary,
// on_scan_boundary, NonrigidFitOptions, NonrigidFitResult, nonrigid_fit.
#include "bindings.h"
#include "head_recon/mesh.h"
#include "head_recon/nonrigid_fit.h"
#include "head_recon/scan_surface.h"

HEAD_RECON_BINDINGS(nonrigid_fit, 1) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  Struct<ScanBoundary>(m, "ScanBoundary", "The open boundary of a scan surface.")
      .field("vertices", &ScanBoundary::vertices,
             "#V of the surface: 1 for a vertex on a boundary edge")
      .field("triangles", &ScanBoundary::triangles,
             "#T of the surface: 1 for a triangle with a boundary vertex")
      .field("edges", &ScanBoundary::edges, "boundary edges (edges of exactly one triangle)");

  m.def("find_scan_boundary", &find_scan_boundary, py::arg("scan"), Release(),
        "Boundary (a ScanBoundary) of the surface's triangles (ScanSurface.triangles, so a\n"
        "quad's diagonal is an interior edge).");
  m.def("on_scan_boundary", &on_scan_boundary, py::arg("scan"), py::arg("boundary"),
        py::arg("triangle"), py::arg("barycentric"),
        "True if the surface point of triangle `triangle` with barycentric (u, v) (as in\n"
        "RayHit) lies on the boundary: every corner carrying a weight above 1e-6 is a boundary\n"
        "vertex.");

  Struct<NonrigidFitOptions>(m, "NonrigidFitOptions", "Options of nonrigid_fit.")
      .field("rebase_from_step", &NonrigidFitOptions::rebase_from_step, "From this outer step on (0-based) the stiffness term keeps the positions at the "
             "start of the step instead of the rest shape's; -1 never re-bases.")
      .field("stiffness", &NonrigidFitOptions::stiffness,
             "Stiffness weights, one per outer step, applied in order (decreasing). Each is the "
             "weight of the edge term relative to a data pair's weight of 1; > 0.")
      .field("iterations_per_step", &NonrigidFitOptions::iterations_per_step,
             "Matching-and-solve rounds per stiffness step (>= 1).")
      .field("max_distance_start", &NonrigidFitOptions::max_distance_start,
             "Pairs farther apart than this are rejected; the threshold shrinks geometrically "
             "from max_distance_start (first step) to max_distance_end (last step). Generic "
             "units (metres); 0 < end <= start.")
      .field("max_distance_end", &NonrigidFitOptions::max_distance_end,
             "The threshold of the last step (see max_distance_start).")
      .field("max_normal_angle_deg", &NonrigidFitOptions::max_normal_angle_deg,
             "A pair is rejected if the scan triangle's normal and the vertex normal make a "
             "larger angle than this, ignoring the sign of either. In [0, 180]; 90 or more "
             "accepts every pair.")
      .field("signed_normals", &NonrigidFitOptions::signed_normals,
             "The scan's triangles face outward, as the mesh's do: normals are compared with "
             "their signs (the back of a thin part is not matched to its front).")
      .field("constraint_weight", &NonrigidFitOptions::constraint_weight,
             "Weight of each constraint (a vertex held at a target position, e.g. a feature "
             "point) relative to a data pair (>= 0).")
      .field("constraint_stiffness_ratio", &NonrigidFitOptions::constraint_stiffness_ratio,
             "At most this times the step's stiffness (>= 0; inf: constraint_weight throughout): "
             "a point held far harder than the membrane around it is pulled out alone.")
      .field("anchor_weight", &NonrigidFitOptions::anchor_weight,
             "Weight pulling every vertex outside the region towards its starting position "
             "(>= 0). Small: far from the face the displacement fades out instead of shifting "
             "the whole head; near the face the stiffness term dominates, so there is no seam.")
      .field("reverse_weight", &NonrigidFitOptions::reverse_weight,
             "Weight of the scan -> mesh pairs (each sampled scan vertex pulls its closest point "
             "on the current mesh), in total relative to as many mesh -> scan pairs as the region "
             "has vertices. >= 0; 0 turns them off.")
      .field("reverse_samples", &NonrigidFitOptions::reverse_samples,
             "Scan vertices sampled for the reverse pairs, at most (every k-th). >= 1.");

  Struct<NonrigidFitResult>(m, "NonrigidFitResult", "Result of nonrigid_fit.")
      .field("V", &NonrigidFitResult::V, "#V by 3 fitted positions")
      .field("matched", &NonrigidFitResult::matched,
             "#V: 1 for a region vertex whose pair was accepted in the last round, else 0.")
      .field("n_matched", &NonrigidFitResult::n_matched, "in the last round")
      .field("n_rejected_boundary", &NonrigidFitResult::n_rejected_boundary,
             "closest point on the scan boundary (last round)")
      .field("n_rejected_normal", &NonrigidFitResult::n_rejected_normal,
             "normals disagree (last round)")
      .field("n_rejected_far", &NonrigidFitResult::n_rejected_far,
             "beyond the threshold (last round)")
      .field("n_reverse_matched", &NonrigidFitResult::n_reverse_matched,
             "scan -> mesh pairs accepted (last round)")
      .field("rounds", &NonrigidFitResult::rounds, "matching-and-solve rounds run");

  m.def("nonrigid_fit", &nonrigid_fit, py::arg("mesh"), py::arg("region"), py::arg("scan"),
        py::arg("boundary"), py::arg("constraint_vertices"), py::arg("constraint_targets"),
        python::options_arg<NonrigidFitOptions>(), py::arg("sliding") = std::vector<int>{},
        py::arg("rest") = Eigen::MatrixXd(), Release(),
        "Fits the mesh to the scan (a ScanSurface with its ScanBoundary): region (#V, 0/1)\n"
        "marks the vertices matched to their closest scan points (pairs on the boundary, with\n"
        "disagreeing normals or too far apart rejected); every vertex moves, the others by the\n"
        "stiffness term alone. constraint_vertices (#K ids) are held towards\n"
        "constraint_targets (#K by 3; pass empty arrays for none); `sliding` lists constraints\n"
        "(rows) forming a chain, such as the face outline, each held to the polyline through\n"
        "the chain's targets instead of its own target. rest (#V by 3, empty for the mesh's\n"
        "own positions) is the shape whose edges the stiffness term keeps. Returns a\n"
        "NonrigidFitResult. Raises InvalidInput for an invalid mesh or one without faces, a\n"
        "bad region, constraints or options; SolverError if a factorisation fails.");
}
