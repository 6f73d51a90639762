// Python bindings of the fine fit: ProjectionMode, FineFitOptions, FineFitResult, fine_fit.
#include "bindings.h"
#include "head_recon/fine_fit.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

HEAD_RECON_BINDINGS(fine_fit, 1) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;

  py::enum_<ProjectionMode>(m, "ProjectionMode",
                            "The line along which a vertex is projected onto the scan.")
      .value("cylindrical", ProjectionMode::cylindrical,
             "Thesis 3.7.2: the ray from the cylinder centre line (the line through "
             "FineFitOptions.axis_origin along +y) outward through the vertex, perpendicular to "
             "the centre line. Where several scan triangles share the vertex's (u, v) (folds such "
             "as the nose wings), the one nearest the vertex along the ray is taken.")
      .value("normal", ProjectionMode::normal,
             "The line through the vertex along its area-weighted vertex normal. Follows the "
             "surface where it turns away from the cylinder axis: under the nose and the chin, "
             "around the ears.");

  Struct<FineFitOptions>(m, "FineFitOptions", "Options of fine_fit.")
      .field("mode", &FineFitOptions::mode, "ProjectionMode: the line a vertex is projected along")
      .field("max_distance", &FineFitOptions::max_distance,
             "A vertex moves only if its target is closer than this (generic-space units, metres "
             "for the template). > 0; inf moves every vertex that has a hit.")
      .field("axis_origin", &FineFitOptions::axis_origin,
             "A point on the cylinder centre line, which runs along +y (cylindrical mode only).")
      .field("max_normal_angle_deg", &FineFitOptions::max_normal_angle_deg,
             "A hit is rejected if the scan triangle's normal makes a larger angle than this with "
             "the vertex normal, ignoring the sign of either: scans do not orient their "
             "triangles consistently, so only the line of the normal is compared. In [0, 180]; "
             "90 or more accepts every hit.")
      .field("signed_normals", &FineFitOptions::signed_normals,
             "The scan's triangles face outward, as the mesh's do: normals are compared with "
             "their signs (the back of a thin part is not matched to its front).")
      .field("smoothing_iterations", &FineFitOptions::smoothing_iterations,
             "Passes of neighbour averaging of the displacement field over the moved vertices "
             "after the projection (>= 0): each moved vertex's displacement becomes the average "
             "of its own and its moved neighbours' (face sides, Jacobi order). Damps scan noise; "
             "the moved vertices then lie near, not exactly on, the scan. Unmoved vertices stay "
             "put.")
      .field("rejected_triangles", &FineFitOptions::rejected_triangles,
             "Empty, or one 0/1 entry per scan triangle (ScanSurface.triangles): a hit on a "
             "triangle marked 1 is rejected (e.g. ScanBoundary.triangles, the triangles at the "
             "scan's holes and crop border).");

  Struct<FineFitResult>(m, "FineFitResult", "Result of fine_fit.")
      .field("V", &FineFitResult::V, "#V by 3 fitted positions")
      .field("moved", &FineFitResult::moved, "#V: 1 if the vertex moved onto the scan, else 0")
      .field("distance", &FineFitResult::distance,
             "#V: how far each vertex moved (0 if it did not)")
      .field("n_moved", &FineFitResult::n_moved, "region vertices moved")
      .field("n_no_hit", &FineFitResult::n_no_hit,
             "Region vertices whose line meets no scan triangle in either direction (or that "
             "have no line: on the centre line in cylindrical mode, no normal in normal mode).")
      .field("n_too_far", &FineFitResult::n_too_far,
             "Region vertices whose line meets the scan only at max_distance or farther.")
      .field("n_rejected_normal", &FineFitResult::n_rejected_normal,
             "Region vertices whose every hit within max_distance failed the normal-angle test.")
      .field("n_rejected_triangle", &FineFitResult::n_rejected_triangle,
             "Region vertices whose every hit within max_distance that passed the normal-angle "
             "test is on a rejected triangle.");

  m.def("fine_fit", &fine_fit, py::arg("mesh"), py::arg("region"), py::arg("scan"),
        python::options_arg<FineFitOptions>(), python::Release(),
        "Moves the region's vertices of `mesh` (the subdivided, rough-fitted generic) onto the\n"
        "scan (a ScanSurface); region is #V with 1 for a vertex that may move. Each region\n"
        "vertex is ray-cast both ways along its projection line (options.mode); the first hit\n"
        "each way is a candidate if it is closer than max_distance, passes the normal-angle\n"
        "test and is not on a rejected triangle; the vertex moves to the nearer candidate and\n"
        "otherwise stays, counted in exactly one of n_no_hit, n_too_far, n_rejected_normal or\n"
        "n_rejected_triangle. Returns a FineFitResult. Raises InvalidInput for an invalid mesh\n"
        "or one without faces, a bad region or options out of range; SolverError if Embree\n"
        "fails.");
}
