#pragma once
// The whole fit (DESIGN.md pipeline): scan + landmarks + template -> a head with the
// template's (subdivided) topology. Chains the stages; each stage's own header documents
// its method.

#include <Eigen/Core>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/fine_fit.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"
#include "head_recon/mesh.h"
#include "head_recon/nonrigid_fit.h"
#include "head_recon/registration.h"

namespace head_recon {

struct FitOptions {
  int subdivision_levels = 1;                       ///< Catmull-Clark (quads) or Loop levels
  ProjectionMode mode = ProjectionMode::normal;      ///< fine-fit projection
  /// Fine fit distance threshold in generic units (metres): a vertex farther than this
  /// from the scan along its ray stays where the non-rigid fit put it. The non-rigid fit
  /// leaves the face within a fraction of a millimetre of the scan, so the projection only
  /// closes the last millimetre; a larger threshold lets rays reach across holes.
  double max_fit_distance = 0.002;
  /// Fine fit passes (>= 1). Each pass after the first carries the facial vertices still
  /// unmoved by the seam's displacement field (along with their fitted neighbours, often
  /// to within max_fit_distance of the scan) and projects them from there; one seam
  /// smoothing of the union of the passes' vertices follows the last pass. Passes stop
  /// early when one moves no vertex.
  int fine_fit_passes = 4;
  /// Non-rigid closest-point fit of the rough-fitted template's facial vertices, before
  /// the subdivision (nonrigid_fit.h); false skips it (the fine fit then starts from the
  /// subdivided rough fit).
  bool nonrigid = true;
  NonrigidFitOptions nonrigid_options;
  double back_of_head_proportion = 1.0;  ///< side-view proportion for the 10 back points
  /// The vertices of the facial key points the landmarks give go to the landmark's
  /// closest point on the scan after the fine fit (when that is within 5 mm and not on the
  /// scan's border), instead of where the projection along their normal put them.
  bool pin_key_points = true;
  Eigen::Index max_hole_edges = 200;     ///< scan holes bounded by more edges stay open
  int reconstruction_threads = 1;        ///< Open3D Poisson threads for point clouds
  bool output_in_scan_frame = true;      ///< false: leave the result in generic space
  /// Called after each stage with the stage's name and the fraction of the fit done, in
  /// (0, 1]. Returning false stops the fit, which then throws Cancelled. May be empty.
  /// Called on the thread that runs fit_head.
  std::function<bool(const std::string& stage, double fraction)> progress;
};

struct StageTime {
  std::string stage;
  double seconds = 0;
};

struct FitReport {
  std::vector<StageTime> seconds;  ///< per stage, in order
  Eigen::Index scan_vertices = 0, scan_faces = 0;
  bool scan_was_point_cloud = false;
  Eigen::Index holes_filled = 0;
  /// Point clouds: the points reconstructed, those within 2 cm of the template's facial
  /// region once registered on the landmarks.
  Eigen::Index cloud_points_used = 0;
  Similarity scan_to_generic;  ///< registration of the scan onto the template
  double registration_rms = 0;  ///< in generic units
  std::vector<std::string> estimated_key_points;
  Eigen::Index feature_points_on_scan = 0;  ///< back-projected hits
  /// Non-rigid fit: facial vertices matched to the scan in its last round, and the pairs
  /// rejected there (closest point on the scan's boundary, normals disagreeing, too far).
  Eigen::Index nonrigid_matched = 0, nonrigid_rejected_boundary = 0, nonrigid_rejected_normal = 0,
               nonrigid_rejected_far = 0;
  /// Fine fit: facial vertices moved over all passes; of those left, the ones whose line
  /// met no scan triangle or met it too far away (last pass).
  Eigen::Index fine_fit_moved = 0, fine_fit_no_hit = 0, fine_fit_too_far = 0;
  /// Facial key points whose vertex was put at the landmark's closest scan point.
  Eigen::Index key_points_pinned = 0;
  Eigen::Index intersections_before_repair = 0, intersections = 0;
  /// Faces turned by more than 90 degrees from the subdivided generic, before and after
  /// the repair (a shut eye's lid may stay turned: the repair leaves the eyelids alone).
  Eigen::Index flipped_before_repair = 0, flipped = 0;
  /// Distances in the output frame's units: scan -> result over the scan's vertices,
  /// result -> scan over the result's fitted (facial) vertices.
  double scan_to_result_mean = 0, scan_to_result_p95 = 0, scan_to_result_max = 0;
  double result_to_scan_mean = 0, result_to_scan_p95 = 0, result_to_scan_max = 0;
  /// Per key landmark: distance between the given landmark and the result's vertex of
  /// that feature point (output units).
  std::vector<std::pair<std::string, double>> landmark_residuals;
  bool topology_identical = false;  ///< faces equal the subdivided template's
  Eigen::Index result_vertices = 0, result_faces = 0;
  double total_seconds = 0;
};

/// The report as one JSON object (the keys the CLI's --report file and the Python
/// binding's report dict share): seconds per stage, counts, registration, fine-fit counts,
/// distances, self-intersections and flips before and after repair, landmark residuals,
/// topology. indent < 0 writes one line.
std::string report_json(const FitReport& report, int indent = -1);

struct FitResult {
  Mesh mesh;  ///< the template's subdivided topology; UVs carried
  Eigen::VectorXi fitted;  ///< #V, 1 where the fine fit moved the vertex onto the scan
  FitReport report;
};

/// Fits the template to a scan (a mesh, or a point cloud that is reconstructed first) from
/// its landmarks (in the scan's frame; key points missing from them are estimated by the
/// template's rule). Throws InvalidInput with a message that says what to fix (empty scan,
/// too few or degenerate landmarks, landmarks far off the scan, a scale that suggests the
/// wrong units), SolverError if a numerical stage fails. Checks after the registration
/// (scan -> template similarity from the registration landmarks):
/// - stated units: when landmarks.units is set it must be a length unit (m, cm, mm, in,
///   ft or their long forms), and the registration scale must be within a factor 3 of the
///   one those units imply for a head of the template's size (t.units); beyond that the
///   stated units are not the data's (a head 1000 times too large or small for them);
/// - head size: the registered scan's bounding-box diagonal must be within a factor 20 of
///   the template's (else the scan and the landmarks are in different units or frames);
/// - on the surface: a registration landmark more than 1 cm (template units) from the scan
///   is named; when none is within 1 cm the scan has no surface in front of the face.
/// Throws Cancelled when options.progress returns false.
FitResult fit_head(const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t,
                   const FitOptions& options = {});

}  // namespace head_recon
