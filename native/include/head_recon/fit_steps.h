#pragma once
// The fit as steps (DESIGN.md pipeline): the options of every stage, the state the steps
// hand on, and one function per step. fit_head (pipeline.h) runs the steps in the order
// they are declared here; each can also be run alone on a state the previous steps (or a
// test) built. Each stage's own header documents its method.

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/feature_points.h"
#include "head_recon/fill_holes.h"
#include "head_recon/fine_fit.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"
#include "head_recon/mesh.h"
#include "head_recon/nonrigid_fit.h"
#include "head_recon/reconstruct.h"
#include "head_recon/registration.h"
#include "head_recon/repair.h"
#include "head_recon/scan_surface.h"
#include "head_recon/seam_smoothing.h"
#include "head_recon/subdivision.h"

namespace head_recon {

/// What register_landmarks accepts as a registration of the scan on the template.
struct RegistrationChecks {
  /// The registration's RMS residual may be at most this fraction of the face's size (the
  /// bounding-box diagonal of the template's registration landmarks); more means the
  /// landmarks do not match the template's layout (wrong order or names). > 0.
  double max_rms_fraction = 0.25;
  /// Stated units (Landmarks::units) must give a head within this factor of the template's
  /// size; beyond it the stated units are not the data's (mm vs m is 1000). >= 1.
  double units_factor = 3.0;
  /// The registered scan's bounding-box diagonal must be within this factor of the
  /// template's, else the scan and the landmarks are in different units or frames. >= 1.
  double head_size_factor = 20.0;
  /// Farthest a registration landmark may be from the scan surface once registered
  /// (template units: 1 cm); place_feature_points names one beyond it. > 0.
  double max_landmark_distance = 0.01;
};

/// Which points of a point cloud prepare_surface reconstructs.
struct CloudCropOptions {
  /// The points within this margin of the bounding box of the template's fitted vertices
  /// (all but the interior and inherited groups), registered on the landmarks, are
  /// reconstructed (template units: 2 cm; the non-rigid fit matches within 12 mm at most).
  /// >= 0.
  double margin = 0.02;
  /// Fewer points there than this is an error: the landmarks are not on the cloud. >= 100
  /// (reconstruct_surface's own minimum).
  Eigen::Index min_points = 100;
};

/// Where pin_key_points puts the vertices of the given facial key points.
struct PinOptions {
  /// Farthest the landmark's closest scan point may be for its vertex to be put there
  /// (template units: 5 mm). >= 0.
  double max_distance = 0.005;
  /// ... and when that point is on the scan's border (a hole's rim, the crop), only when
  /// within this (1 mm): a landmark on the rim (a nose wing by a nostril hole) is there,
  /// one over the hole is not. >= 0.
  double on_border_distance = 0.001;
  /// A pinned vertex's move carries the fitted surface around it along, over this many
  /// times the move's length (along the surface; 0 moves the pinned vertex alone), at
  /// least spread_min_radius (template units): the neighbours on the scan go back onto
  /// it, so a landmark drags its surroundings along the scan, not one vertex into a spike;
  /// a face the spread would turn over (against the generic, past repair.min_cos) keeps
  /// its corners where they were. 6 (3 before) on the ICT validation's tune half: the
  /// outline's pins fold the jaw less (tune02_e3: 650 -> 260 pairs before the repair),
  /// truth -> result 0.460 -> 0.420 mm median, P95 2.02 -> 1.97 (docs/design.md).
  double spread = 6.0;
  double spread_min_radius = 0.003;
  /// The pairs that meet on a shut eye or a closed mouth (meeting_pairs) are pinned at
  /// least this far apart (template units: 0.2 mm) along their direction on the generic,
  /// each moved half the shortfall: placement noise that puts an upper lid's point below
  /// the lower lid's would otherwise pin the lids crossed. >= 0.
  double min_separation = 0.0002;
  /// The face outline's points (iBUG 0-16) are pinned too, each to the scan's closest point
  /// of its place on the outline's polyline; false leaves them to the non-rigid fits, where
  /// they slide along the jaw line.
  bool outline = true;
};

struct FitOptions {
  // --- What the fit does.
  /// Catmull-Clark (quads) or Loop levels of the result, 0 to 3 here; the template and
  /// the rough fit are subdivided alike.
  SubdivideOptions subdivide;
  /// Non-rigid closest-point fit of the rough-fitted template's facial vertices, before
  /// the subdivision (nonrigid_fit.h); false skips it (the fine fit then starts from the
  /// subdivided rough fit).
  bool nonrigid = true;
  /// A second non-rigid fit, of the subdivided fit's vertices (nonrigid_refine), before the
  /// fine fit: at the finer level and a lower stiffness it closes what the first left
  /// (about a millimetre over the face, more on the ears, jaw and neck), so the projection
  /// only moves vertices a fraction of a millimetre and makes no folds; false skips it.
  bool refine = true;
  /// The shape whose edges the first non-rigid fit's stiffness term keeps: the generic
  /// plus this share of the rough fit's displacement, in [0, 1]. 1 keeps the rough fit's
  /// own shape, and with it the folds the feature points alone make (an open jaw folds
  /// under the chin and along the jaw line; noisy points crumple the lips and brows); 0
  /// keeps the generic's, which loses the identity the feature points gave where the scan
  /// is far. The fit starts from the rough fit either way. On the ICT validation's tune half
  /// 0.25 took the worst scan -> result from 2.8 to 1.1 mm mean and the worst flips from
  /// 471 to 35, for about the same median.
  double nonrigid_rest_rough = 0.25;
  /// Fine fit passes (>= 1). Each pass after the first carries the facial vertices still
  /// unmoved by the seam's displacement field (seam_carry; along with their fitted
  /// neighbours, often to within fine_fit.max_distance of the scan) and projects them from
  /// there; one seam smoothing (seam_smoothing) of the union of the passes' vertices
  /// follows the last pass. Passes stop early when one moves no vertex.
  int fine_fit_passes = 4;
  /// The vertices of the facial key points the landmarks give go to the landmark's
  /// closest point on the scan after the first fine-fit pass (within the limits of pin),
  /// instead of where the projection along their normal put them.
  bool pin_key_points = true;
  /// Template vertex groups kept as the generic wherever the scan has surface: what the user
  /// excludes (hair or a cap over the scalp, a collar over the neck, props). Every other
  /// vertex but the inner mouth and the eye sockets is fitted where the scan has surface.
  /// Names must be the template's vertex groups.
  std::vector<std::string> inherit_groups;
  /// Template vertex groups fitted by the first non-rigid fit alone (stiff, on the
  /// template's own vertices), not refined or projected: the generic's ears are a simple
  /// shell, and pulled closer onto a scanned ear they fold through themselves. Names that
  /// are not vertex groups of the template are ignored.
  std::vector<std::string> coarse_groups = {"ears"};
  /// Template vertex groups whose fitted shape is replaced, each connected part on its own,
  /// by the generic's under the similarity that best maps it onto the fit (Umeyama, all of
  /// the part's vertices): the part keeps the place, size and turn the fit gives it and
  /// the generic's clean shape. For thin shells a projection folds through themselves: the
  /// generic's ears. Names that are not vertex groups of the template are ignored.
  std::vector<std::string> rigid_groups = {"ears"};
  /// Rings from a rigid part's border over which the fit blends into the carried shape
  /// (the border itself keeps the fit). >= 1.
  int rigid_blend_rings = 3;
  double back_of_head_proportion = 1.0;  ///< side-view proportion for the 10 back points
  bool output_in_scan_frame = true;      ///< false: leave the result in generic space
  /// Called after each stage with the stage's name and the fraction of the fit done, in
  /// (0, 1]. Returning false stops the fit, which then throws Cancelled. May be empty.
  /// Called on the thread that runs fit_head.
  std::function<bool(const std::string& stage, double fraction)> progress;

  // --- Every stage's own options, as the fit uses them.
  RegisterOptions registration;  ///< scan -> template similarity from the landmarks
  RegistrationChecks registration_checks;
  /// A mesh scan's holes; boundary loops of more than max_hole_edges stay open.
  FillHolesOptions fill_holes;
  /// A mesh scan of more than decimate_above triangles (after the hole filling) is fitted on
  /// a copy decimated to about decimate_to (decimate.h): 1M triangles are edges of some
  /// 0.5 mm on a head, finer than the fitted head's vertices sample, and the scan's search
  /// structures grow with its triangles (5M took 1.9 GB). 0 never decimates.
  Eigen::Index decimate_above = 1500000;
  Eigen::Index decimate_to = 1000000;
  CloudCropOptions cloud_crop;
  /// A point cloud's surface. target_resolution 0 (the default) gives the median facial
  /// edge of the fitted mesh in the scan's units (the trimming's reach), and with depth 0
  /// (the default) the octree's cells are up to cloud_cell_edges such edges: as fine as the
  /// fitted face's edges, and no finer (the fit cannot show detail its own vertices do not
  /// sample); threads 1 by default.
  ReconstructOptions reconstruct = [] {
    ReconstructOptions o;
    o.threads = 1;
    return o;
  }();
  /// A point cloud's Poisson depth, when reconstruct.depth and target_resolution are 0: the
  /// smallest whose finest cell is at most this many median facial edges of the fitted
  /// mesh (> 0). On the benchmark's 100k-point cloud 1 gives depth 8 (1.1 mm cells for
  /// 2.0 mm edges) and 1.5 depth 7 (2.2 mm): a quarter of the Poisson time, but on the
  /// validation's clouds the worst landmark residual rose from 1.27 to 2.30 mm (the coarser
  /// surface rounds the corners of the eyes and mouth) and one more case intersected itself.
  double cloud_cell_edges = 1.0;
  /// The facial non-key feature points onto the scan along the front view; a hit farther
  /// than max_distance (2 cm) from the derived point is a miss.
  BackprojectOptions backproject = [] {
    BackprojectOptions o;
    o.max_distance = 0.02;
    return o;
  }();
  /// The non-rigid fit (used when nonrigid is true). place_scan winds the scan's faces
  /// outward, so normals are compared with their signs. Its rest shape is re-based from
  /// the second step on, so the large differences the first step leaves (an open jaw, a
  /// wide face) are closed by the later, softer steps instead of held back by the rest
  /// shape; a last step at stiffness 1 closes the face further. The feature points weigh
  /// at most half the step's stiffness (constraint_stiffness_ratio): held at full weight
  /// by the softest steps, a point went through its neighbours (an open jaw's jaw angle).
  NonrigidFitOptions nonrigid_fit = [] {
    NonrigidFitOptions o;
    o.signed_normals = true;
    o.stiffness = {200.0, 80.0, 30.0, 12.0, 5.0, 2.0, 1.0};
    o.rebase_from_step = 1;
    o.constraint_stiffness_ratio = 0.5;
    return o;
  }();
  /// Every fine-fit pass. mode is the projection; max_distance (template units, metres)
  /// 2 mm: a vertex farther than this from the scan along its ray stays where the
  /// non-rigid fit put it (the non-rigid fit leaves the face within a fraction of a
  /// millimetre of the scan, so the projection only closes the last millimetre; a larger
  /// threshold lets rays reach across holes). rejected_triangles is set by the fit (the
  /// scan boundary's triangles: never onto a hole's rim or the crop border).
  FineFitOptions fine_fit = [] {
    FineFitOptions o;
    o.max_distance = 0.002;
    o.signed_normals = true;
    return o;
  }();
  /// The refinement of the subdivided fit (used when refine is true): low stiffness, short
  /// reach, signed normals, feature points at most half the stiffness.
  NonrigidFitOptions nonrigid_refine = [] {
    NonrigidFitOptions o;
    o.stiffness = {8.0, 3.0, 1.0};
    o.constraint_stiffness_ratio = 0.5;
    o.max_distance_start = 0.006;
    o.max_distance_end = 0.0015;
    o.signed_normals = true;
    return o;
  }();
  PinOptions pin;  ///< used when pin_key_points is true
  /// The field that carries the facial vertices not yet fitted between fine-fit passes:
  /// only they are evaluated, so the dense solve dominates, and a subsample of the border
  /// (max_centres 400 of some 700) carries them as well; no rings are relaxed. followers
  /// is set by the fit (the facial vertices still unmoved).
  SeamSmoothingOptions seam_carry = [] {
    SeamSmoothingOptions o;
    o.rings = 0;
    o.max_centres = 400;
    return o;
  }();
  /// The last smoothing of the whole seam, from the positions before the fine fit.
  SeamSmoothingOptions seam_smoothing;
  /// Both repair passes. locked and intersections are set by the fit (the lip contours, an
  /// open slit's lid margins and pinned key points, and the eyelids in the second pass). The
  /// region grows by at most 6 rings (max_extra_rings): each further ring smooths more of
  /// the fitted surface towards the fit before the projection (on the ICT validation heads,
  /// 50 rings made the face's scan -> result 2 to 4 times larger and removed a third of the
  /// self-intersections). A face counts as flipped from 88 degrees on (min_cos 0.035), so
  /// none is left standing on edge to the generic's layout (with 0, three validation cases
  /// ended with one face at 89-91 degrees, on either side of 90 from one run to the next).
  RepairOptions repair = [] {
    RepairOptions o;
    o.max_extra_rings = 6;
    o.min_cos = 0.035;
    return o;
  }();
  /// When the repair leaves faults it is run again (with the release) from a neighbourhood
  /// this many rings around each fault instead of repair.rings, and that result is kept
  /// only if it leaves none. A fold inside a thin part (an ear's shell) can take more than
  /// the default 2 rings to undo, and the region's growth (max_extra_rings) adds rings
  /// only around faults that are still there. <= repair.rings runs no retry.
  int repair_retry_rings = 4;
  /// When faults remain after that, the repair is run again with the region free to grow
  /// this many rings, and that result is kept only if it leaves none.
  /// <= repair.max_extra_rings runs no such attempt.
  int repair_fallback_rings = 50;
  /// Faults the locks hold in place after both repair passes (a landmark pinned where
  /// noise puts it across the lid or lip beside it, a lid margin or lip contour fitted into
  /// a fold) are repaired with the locks near them released, and each released patch then
  /// blended back towards its locked positions as far as it stays clean
  /// (repair_releasing_locks against the fit before the refinement, then against the
  /// generic; the pinned landmarks released last). rounds = 0 keeps every lock. On the ICT
  /// validation this made all 42 cases free of self-intersections (31 with the locks kept)
  /// and 39 free of flips too (22; all 42 with repair.min_cos), with scan -> result and
  /// truth -> result unchanged; each released pin is then pulled back on its own
  /// (pin_rings), which left the given landmarks at most 2.05 mm from the given points
  /// (3.2 mm without; docs/design.md, "Locks that hold a fault").
  ReleaseOptions repair_release;
  /// The report counts the scan's points farther than this from the result (template
  /// units, > 0; 5 mm on the generic head): surface the head does not follow, such as
  /// shoulders, hair, a collar or a prop, for the user to leave out or crop.
  double unfollowed_distance = 0.005;
};

/// Throws InvalidInput naming the field when options are out of the ranges FitOptions
/// documents (the stages check their own options when they run).
void check_fit_options(const FitOptions& options);

struct StageTime {
  std::string stage;
  double seconds = 0;
};

struct FitReport {
  std::vector<StageTime> seconds;  ///< per stage, in order
  Eigen::Index scan_vertices = 0, scan_faces = 0;
  bool scan_was_point_cloud = false;
  Eigen::Index holes_filled = 0;
  /// The hole-filled scan's triangles when it was decimated (FitOptions::decimate_above;
  /// scan_vertices and scan_faces are then the decimated copy's), else 0; the grid cell.
  Eigen::Index scan_decimated_from = 0;
  double decimation_cell = 0;  ///< scan units
  /// Point clouds: the points reconstructed, those within cloud_crop.margin of the
  /// template's facial region once registered on the landmarks.
  Eigen::Index cloud_points_used = 0;
  Similarity scan_to_generic;  ///< registration of the scan onto the template
  double registration_rms = 0;  ///< in generic units
  std::vector<std::string> estimated_key_points;
  Eigen::Index feature_points_on_scan = 0;  ///< back-projected hits
  /// Non-rigid fit: facial vertices matched to the scan in its last round, and the pairs
  /// rejected there (closest point on the scan's boundary, normals disagreeing, too far).
  Eigen::Index nonrigid_matched = 0, nonrigid_rejected_boundary = 0, nonrigid_rejected_normal = 0,
               nonrigid_rejected_far = 0;
  /// Fine fit: facial vertices moved over all passes (and pinned); of those left, the ones
  /// whose line met no scan triangle or met it too far away (last pass).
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
  /// The fitted scan's points farther than unfollowed_distance (output units, as
  /// FitOptions::unfollowed_distance converted) from the result, of scan_points_measured.
  Eigen::Index scan_unfollowed = 0, scan_points_measured = 0;
  double unfollowed_distance = 0;
  /// Per key landmark: distance between the given landmark and the result's vertex of
  /// that feature point (output units).
  std::vector<std::pair<std::string, double>> landmark_residuals;
  bool topology_identical = false;  ///< faces equal the subdivided template's
  Eigen::Index result_vertices = 0, result_faces = 0;
  double total_seconds = 0;
};

/// What the steps hand on. Each field is written by the step named with it and read by
/// the later ones; a step throws InvalidInput when a field it reads is missing.
struct FitState {
  // register_landmarks
  Landmarks given;      ///< the caller's landmarks, in the scan's frame
  Landmarks completed;  ///< given plus the estimated key points, in the scan's frame
  std::vector<std::string> registration_landmarks;  ///< the template's ones given, in order
  RegisterResult registration;                      ///< scan -> template

  // prepare_surface: the surface fitted (holes filled, or a cloud's face reconstructed),
  // in the scan's frame; then place_scan moves it into the template's frame.
  Mesh scan;
  /// #V of the template: 1 for its facial vertices (face, lips, eyelids). Found where
  /// first needed: prepare_surface for a cloud, else fit_nonrigid.
  Eigen::VectorXi facial;
  /// #V of the template: 1 for the vertices matched to the scan (all but the inner mouth,
  /// the eye sockets and FitOptions::inherit_groups). Found by fit_nonrigid when empty.
  Eigen::VectorXi fitted;

  // place_scan
  Landmarks key;  ///< completed, in the template's frame
  std::shared_ptr<const ScanSurface> surface;  ///< over scan (template frame)
  ScanBoundary boundary;                       ///< of surface

  // place_feature_points
  Eigen::MatrixXd targets;  ///< #points by 3, row i for t.points[i]: where each goes
  std::vector<int> on_scan;  ///< indices into t.points whose target is on the scan

  // fit_rough, fit_nonrigid: the template's topology.
  Mesh rough;

  /// subdivide_fit: the rough (non-rigid) fit subdivided, labels 1 on the fitted vertices;
  /// refine_nonrigid refines its positions, the fine fit leaves them (the repair's first
  /// reference when nothing was refined; carry_rigid_groups writes the carried parts in).
  SubdivisionResult subdivided;
  /// refine_nonrigid: subdivided.mesh.V as subdivide_fit left it (the repair's first
  /// reference: smoother than the refined fit, which may fold where it pulled hardest).
  /// Empty when nothing was refined.
  Eigen::MatrixXd unrefined;

  // fit_fine, pin_key_points, smooth_fit_seam, repair_fit: #V of subdivided.mesh.
  Eigen::MatrixXd V;      ///< #V by 3 fitted positions
  Eigen::VectorXi moved;  ///< #V: 1 where the vertex was put on the scan
  std::vector<int> pinned_vertices;  ///< the vertices pin_key_points put on the scan

  /// The template subdivided alike (labels 1 on the eyelids): the flips' and the second
  /// repair pass's reference and the result's topology. subdivide_generic builds it
  /// (fit_head on a second thread); repair_fit builds it when empty.
  SubdivisionResult generic;

  // measure_fit
  Mesh output;  ///< the result in the output frame, the subdivided template's topology

  FitReport report;
};

/// The template subdivided as the fit's result is (FitOptions::subdivide), with its eyelids
/// as labels: FitState::generic.
SubdivisionResult subdivide_generic(const HeadTemplate& t, const SubdivideOptions& options);

/// 1. Completes the key points the landmarks miss (complete_key_points), registers the
/// scan on the template's registration landmarks (a similarity) and checks the
/// registration: at least 3 registration landmarks; RMS within
/// registration_checks.max_rms_fraction of the face; stated units (landmarks.units, a
/// length unit m, cm, mm, in, ft or their long forms) giving a head within units_factor of
/// the template's size (t.units); the registered scan within head_size_factor of the
/// template's size. Writes given, completed, registration_landmarks, registration and the
/// report's registration fields. Throws InvalidInput saying what to fix.
void register_landmarks(FitState& state, const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t,
                        const FitOptions& options);

/// 2. The surface to fit, in the scan's frame: a mesh with its small holes filled
/// (options.fill_holes), or a point cloud's points within cloud_crop.margin of the
/// template's facial region (registered) reconstructed (options.reconstruct). Needs the
/// registration. Writes scan, the report's scan counts, holes_filled and
/// cloud_points_used (and facial for a cloud). Throws InvalidInput for a cloud with fewer
/// than cloud_crop.min_points there, or what the stage throws.
void prepare_surface(FitState& state, const Mesh& scan, const HeadTemplate& t, const FitOptions& options);

/// 3. Moves the prepared scan (and its normals) and the completed landmarks into the
/// template's frame, winds the scan's faces outward (consistently over each connected
/// piece, each piece away from the head's centre) and builds the scan's BVH and boundary.
/// Writes scan, key, surface, boundary.
void place_scan(FitState& state);

/// 4. Feature points: checks the registration landmarks lie within
/// registration_checks.max_landmark_distance of the scan (InvalidInput naming the first
/// one that does not, or saying none does); derives the non-key points from the key ones
/// (hand-placed non-key points are used as given) and back-projects the facial ones onto
/// the scan along the front view (options.backproject). Writes targets, on_scan (the given
/// key points, then the back-projected hits) and feature_points_on_scan.
void place_feature_points(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 5. Rough fit: the region-aware RBF (the lips ignore each other's feature points) from
/// the template's feature points to their targets, and the back-of-head points
/// (back_of_head_proportion) when the template has them. Writes rough.
void fit_rough(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 6. Non-rigid closest-point fit of rough's facial vertices onto the scan, the rest
/// following through the stiffness term, the feature points on the scan held at their
/// targets (options.nonrigid_fit); nothing when options.nonrigid is false. Writes rough,
/// facial when empty, and the report's non-rigid counts.
void fit_nonrigid(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 7. Subdivides rough (options.subdivide), carrying the facial mask as labels. Writes
/// subdivided (and facial when empty).
void subdivide_fit(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 7b. The refinement: the subdivided fit's labelled vertices onto the scan by a second
/// non-rigid fit (options.nonrigid_refine), the given feature points held; nothing when
/// options.refine or options.nonrigid is false. Writes subdivided.mesh.V.
void refine_nonrigid(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 8. The first fine-fit pass: the facial vertices of the subdivided fit onto the scan
/// (options.fine_fit), never onto the scan boundary's triangles. Writes V, moved and the
/// report's fine-fit counts.
void fit_fine(FitState& state, const FitOptions& options);

/// 9. The given facial key points' vertices (on_scan) go to the landmark's closest point on
/// the scan, within options.pin; nothing when options.pin_key_points is false. Writes V,
/// moved, pinned_vertices, key_points_pinned and fine_fit_moved.
void pin_key_points(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 10. The further fine-fit passes (fine_fit_passes - 1; each carries the facial vertices
/// still unmoved by the seam's field, seam_carry, then projects them) and the smoothing of
/// the whole seam (seam_smoothing). Writes V, moved and the report's fine-fit counts.
void smooth_fit_seam(FitState& state, const FitOptions& options);

/// 10b. The rigid groups (options.rigid_groups) carried: each connected part of them set to
/// the subdivided generic's under the similarity that best maps the part onto state.V,
/// blended into the fit over options.rigid_blend_rings rings from its border. Writes V, the
/// carried rows of the repair's references (subdivided.mesh.V, unrefined) and generic when
/// empty.
void carry_rigid_groups(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 11. Repair without changing the topology; the lip contours, the lid margins of an open
/// slit and the pinned vertices stay put. First against the subdivided fit before the
/// refinement (before the fine fit when nothing was refined), then, if intersections or
/// flips remain, against the subdivided generic (whose layout is clean) with its eyelids left alone too
/// (a shut eye turns its lid over). Writes V, generic when empty, and the report's
/// intersections and flips.
void repair_fit(FitState& state, const HeadTemplate& t, const FitOptions& options);

/// 12. Measures in the template's frame, scaled into the output frame's units: scan ->
/// result over the prepared scan's vertices, result -> scan over the moved vertices, the
/// given landmarks' residuals, the topology. Writes output (the result in the output
/// frame: the scan's when options.output_in_scan_frame) and the report's measures.
void measure_fit(FitState& state, const HeadTemplate& t, const FitOptions& options);

}  // namespace head_recon
