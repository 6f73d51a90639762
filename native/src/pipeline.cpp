#include "head_recon/pipeline.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <future>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "head_recon/distance.h"
#include "head_recon/exceptions.h"
#include "head_recon/feature_points.h"
#include "head_recon/fill_holes.h"
#include "head_recon/nonrigid_fit.h"
#include "head_recon/rbf.h"
#include "head_recon/reconstruct.h"
#include "head_recon/repair.h"
#include "head_recon/scan_surface.h"
#include "head_recon/seam_smoothing.h"
#include "head_recon/subdivision.h"

namespace head_recon {
namespace {

using Clock = std::chrono::steady_clock;

/// Stages fit_head times, for the progress fraction.
constexpr int kStageCount = 10;
// Border centres of the field that carries the facial vertices not yet fitted between
// fine-fit passes: only those vertices are evaluated, so the dense solve dominates, and a
// subsample of the border (400 of some 700) carries them as well; the last smoothing uses
// the whole border.
constexpr Eigen::Index kCarryCentres = 400;
// Farthest a given key point may be from the scan for its vertex to be put on the scan at
// the landmark's closest point (generic units: 5 mm).
constexpr double kPinDistance = 0.005;
// ... and on the scan's border (a hole's rim, the crop) only when within 1 mm: a landmark
// on the rim (a nose wing by a nostril hole) is there, one over the hole is not.
constexpr double kPinOnBorderDistance = 0.001;
// A point cloud is reconstructed within this margin of the template's facial region
// (generic units: 2 cm; the non-rigid fit matches within 12 mm at most), and needs this
// many points there.
constexpr double kCloudMargin = 0.02;
constexpr size_t kMinCloudPoints = 100;

/// Times one stage into the report and tells the caller's progress callback, which may
/// stop the fit.
class StageTimer {
 public:
  StageTimer(FitReport& report, const FitOptions& options)
      : report_(report), options_(options), start_(Clock::now()) {}
  void done(const std::string& stage) {
    const auto now = Clock::now();
    report_.seconds.push_back({stage, std::chrono::duration<double>(now - start_).count()});
    start_ = now;
    if (!options_.progress) return;
    const double fraction = std::min(1.0, static_cast<double>(report_.seconds.size()) / kStageCount);
    if (!options_.progress(stage, fraction)) throw Cancelled("fit: cancelled after the " + stage + " stage");
  }

 private:
  FitReport& report_;
  const FitOptions& options_;
  Clock::time_point start_;
};

std::string mm(double metres) {
  std::ostringstream s;
  s.precision(3);
  s << metres * 1000 << " mm";
  return s.str();
}

/// Metres in one unit of a length unit's name (m, cm, mm, in, ft and their long forms,
/// case-insensitive); 0 for a name it does not know.
double metres_per_unit(std::string units) {
  std::transform(units.begin(), units.end(), units.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const std::pair<double, std::vector<std::string>> known[] = {
      {1.0, {"m", "metre", "metres", "meter", "meters"}},
      {0.01, {"cm", "centimetre", "centimetres", "centimeter", "centimeters"}},
      {0.001, {"mm", "millimetre", "millimetres", "millimeter", "millimeters"}},
      {0.0254, {"in", "inch", "inches"}},
      {0.3048, {"ft", "foot", "feet"}}};
  for (const auto& [metres, names] : known)
    if (std::find(names.begin(), names.end(), units) != names.end()) return metres;
  return 0;
}

/// "1000 times" style factor for a message.
std::string times(double factor) {
  std::ostringstream s;
  if (factor < 10) {
    s.precision(2);
    s << factor;
  } else {
    s << std::llround(factor);
  }
  s << " times";
  return s.str();
}

/// Checks the registration scale (scan units -> template units) against the units the
/// landmark file states: a real head is within a factor 3 of the generic's size, so a
/// factor beyond that means the stated units are not the data's (mm vs m is 1000).
void check_stated_units(const Landmarks& landmarks, const HeadTemplate& t, double scale) {
  if (landmarks.units.empty()) return;
  const double stated = metres_per_unit(landmarks.units);
  const std::string file = landmarks.source.empty() ? "the landmarks" : landmarks.source;
  if (stated == 0)
    throw InvalidInput("fit: " + file + ": unknown units '" + landmarks.units +
                       "'; use m, cm, mm, in or ft, or leave 'units' out");
  const double generic = metres_per_unit(t.units);
  if (generic == 0) return;
  // The face in metres if the data were in the stated units, relative to the generic's.
  const double ratio = stated / (scale * generic);
  if (ratio <= 3 && ratio >= 1.0 / 3) return;
  std::string guess;
  double best = 0;
  for (const char* u : {"m", "cm", "mm", "in"}) {
    const double r = metres_per_unit(u) / (scale * generic);
    const double closeness = std::min(r, 1 / r);
    if (closeness > best) best = closeness, guess = u;
  }
  throw InvalidInput("fit: " + file + " says units '" + landmarks.units + "' but its face is " +
                     times(ratio > 1 ? ratio : 1 / ratio) + (ratio > 1 ? " larger" : " smaller") +
                     " than a head in " + landmarks.units + ": the scan and landmarks look like " +
                     guess + "; correct 'units' or rescale them");
}

/// The template's facial groups: the surface a front scan shows and the fit pulls onto it.
constexpr const char* kFacialGroups[] = {"face", "upper_lip", "lower_lip", "eyelids"};

bool is_facial(const std::string& region) {
  return std::find(std::begin(kFacialGroups), std::end(kFacialGroups), region) != std::end(kFacialGroups);
}

/// 1 for the vertices of the template's vertex groups `groups` (those it has), else 0.
template <std::size_t N>
Eigen::VectorXi group_mask(const HeadTemplate& t, const char* const (&groups)[N]) {
  Eigen::VectorXi mask = Eigen::VectorXi::Zero(t.mesh.V.rows());
  for (const char* group : groups) {
    const auto it = t.vertex_groups.find(group);
    if (it == t.vertex_groups.end()) continue;
    for (int v : it->second) mask[v] = 1;
  }
  return mask;
}

/// 1 for the vertices of the template's facial groups (face, lips, eyelids), else 0.
Eigen::VectorXi facial_mask(const HeadTemplate& t) {
  Eigen::VectorXi mask = group_mask(t, kFacialGroups);
  if (mask.sum() == 0)
    throw InvalidInput(t.json_path + ": vertex_groups has no 'face' group (the facial region to fit)");
  return mask;
}

/// Median length of the edges between facial vertices of the template once subdivided
/// `levels` times (each level halves an edge), in generic units. facial is facial_mask(t).
double facial_edge_length(const HeadTemplate& t, const Eigen::VectorXi& facial, int levels) {
  std::vector<double> lengths;
  const Eigen::MatrixXi& F = t.mesh.F;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      if (a < b && facial[a] && facial[b]) lengths.push_back((t.mesh.V.row(a) - t.mesh.V.row(b)).norm());
    }
  }
  if (lengths.empty()) throw InvalidInput(t.json_path + ": the template's facial region has no edge");
  std::nth_element(lengths.begin(), lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2), lengths.end());
  return std::ldexp(lengths[lengths.size() / 2], -levels);
}

/// 1 for the vertices of the template's eyelids group, else 0.
Eigen::VectorXi eyelid_mask(const HeadTemplate& t) { return group_mask(t, {"eyelids"}); }

/// Region label of every template vertex (thesis 3.6.3): lower lip 0, upper lip 1, else 2.
Eigen::VectorXi lip_regions(const HeadTemplate& t) {
  Eigen::VectorXi region = Eigen::VectorXi::Constant(t.mesh.V.rows(), kElsewhere);
  for (int v : t.lips.region_lower) region[v] = kLowerLip;
  for (int v : t.lips.region_upper) region[v] = kUpperLip;
  return region;
}

}  // namespace

FitResult fit_head(const Mesh& scan_in, const Landmarks& landmarks_in, const HeadTemplate& t,
                   const FitOptions& options) {
  FitResult result;
  FitReport& report = result.report;
  const auto start = Clock::now();
  StageTimer timer(report, options);
  if (options.subdivision_levels < 0 || options.subdivision_levels > 3)
    throw InvalidInput("fit: subdivision levels must be 0 to 3");
  if (!(options.max_fit_distance > 0)) throw InvalidInput("fit: the fine-fit distance threshold must be positive");
  if (options.fine_fit_passes < 1) throw InvalidInput("fit: the fine fit needs at least one pass");

  // The subdivided generic (the reference of the flip count and the repair's second pass,
  // and the topology the result must have) depends on the template alone: it is built on
  // a second thread while the scan is prepared.
  SubdivideOptions so;
  so.levels = options.subdivision_levels;
  std::future<SubdivisionResult> generic_future =
      std::async(std::launch::async, [&t, so] { return subdivide(t.mesh, so, {}, eyelid_mask(t)); });

  validate_mesh(scan_in, "scan");
  report.scan_was_point_cloud = scan_in.is_point_cloud();

  // 1. Landmarks: estimate missing key points, register on the registration landmarks. The
  // similarity needs the landmarks only; it is found first so the scan's size can be
  // checked, and a point cloud's reconstruction resolution chosen, in generic units.
  const Landmarks landmarks = complete_key_points(landmarks_in, t);
  report.estimated_key_points = landmarks.estimated;
  std::vector<std::string> used;
  for (const std::string& name : t.registration_landmarks)
    if (landmarks.points.count(name)) used.push_back(name);
  if (used.size() < 3)
    throw InvalidInput("fit: the landmarks hold " + std::to_string(used.size()) +
                       " of the template's registration landmarks; at least 3 are needed (eye corners, nose, mouth)");
  Eigen::MatrixXd src(static_cast<Eigen::Index>(used.size()), 3), dst(src.rows(), 3);
  for (size_t i = 0; i < used.size(); ++i) {
    src.row(static_cast<Eigen::Index>(i)) = landmarks.points.at(used[i]).transpose();
    dst.row(static_cast<Eigen::Index>(i)) = t.points[static_cast<size_t>(t.index_of(used[i]))].position.transpose();
  }
  const RegisterResult reg = register_similarity(src, dst);
  report.scan_to_generic = reg.transform;
  report.registration_rms = reg.rms_residual;
  const double face_size = (dst.colwise().maxCoeff() - dst.colwise().minCoeff()).norm();
  if (reg.rms_residual > 0.25 * face_size)
    throw InvalidInput("fit: the registration landmarks do not match the template's layout (RMS " +
                       mm(reg.rms_residual) + " after registration): check the landmark order and names");
  check_stated_units(landmarks_in, t, reg.transform.scale);
  {
    // The scan registered on the landmarks must be of a head's size: a factor 20 off means
    // the scan and the landmarks are in different units or frames. (A similarity scales
    // every extent alike.)
    const double head = (t.mesh.V.colwise().maxCoeff() - t.mesh.V.colwise().minCoeff()).norm();
    const double extent =
        reg.transform.scale * (scan_in.V.colwise().maxCoeff() - scan_in.V.colwise().minCoeff()).norm();
    const double ratio = extent / head;
    if (ratio < 0.05 || ratio > 20)
      throw InvalidInput(
          "fit: registered on the landmarks, the scan is " + times(ratio > 1 ? ratio : 1 / ratio) +
          (ratio > 1 ? " larger" : " smaller") +
          " than a head: the scan and the landmarks are in different units or frames");
  }

  // 2. Surface: reconstruct a point cloud, fill small holes of a mesh.
  // The template's facial mask, found once where it is first needed (a point cloud's
  // reconstruction, else the non-rigid fit): a template without facial groups throws there.
  Eigen::VectorXi facial;
  Mesh scan;
  if (scan_in.is_point_cloud()) {
    ReconstructOptions ro;
    ro.threads = options.reconstruction_threads;
    facial = facial_mask(t);
    // Poisson cells as fine as the fitted face's edges, and no finer: the fit cannot show
    // detail its own vertices do not sample.
    ro.target_resolution =
        facial_edge_length(t, facial, options.subdivision_levels) / reg.transform.scale;
    // Only the part of the cloud the fit uses is reconstructed: the points within
    // kCloudMargin of the template's facial region, registered on the landmarks. The
    // octree spans them alone, so its cells are finer for the same depth.
    Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (Eigen::Index v = 0; v < facial.size(); ++v)
      if (facial[v]) {
        lo = lo.cwiseMin(t.mesh.V.row(v));
        hi = hi.cwiseMax(t.mesh.V.row(v));
      }
    lo.array() -= kCloudMargin;
    hi.array() += kCloudMargin;
    const Eigen::MatrixXd in_generic = reg.transform.apply(scan_in.V);
    std::vector<Eigen::Index> used_points;
    for (Eigen::Index i = 0; i < in_generic.rows(); ++i)
      if ((in_generic.row(i).array() >= lo.array()).all() && (in_generic.row(i).array() <= hi.array()).all())
        used_points.push_back(i);
    if (used_points.size() < kMinCloudPoints)
      throw InvalidInput("fit: registered on the landmarks, " + std::to_string(used_points.size()) + " of the cloud's " +
                         std::to_string(scan_in.V.rows()) +
                         " points lie at the face; the landmarks are not on this scan, or in another frame");
    Eigen::MatrixXd points(static_cast<Eigen::Index>(used_points.size()), 3);
    Eigen::MatrixXd normals(scan_in.has_normals() ? points.rows() : 0, 3);
    for (size_t i = 0; i < used_points.size(); ++i) {
      points.row(static_cast<Eigen::Index>(i)) = scan_in.V.row(used_points[i]);
      if (normals.rows()) normals.row(static_cast<Eigen::Index>(i)) = scan_in.N.row(used_points[i]);
    }
    report.cloud_points_used = points.rows();
    scan = reconstruct_surface(points, normals, ro).mesh;
    timer.done("reconstruct");
  } else {
    FillHolesOptions fo;
    fo.max_hole_edges = options.max_hole_edges;
    FillHolesResult filled = fill_holes(scan_in, fo);
    report.holes_filled = static_cast<Eigen::Index>(filled.filled.size());
    scan = std::move(filled.mesh);
    timer.done("fill_holes");
  }
  report.scan_vertices = scan.V.rows();
  report.scan_faces = scan.F.rows();
  scan.V = reg.transform.apply(scan.V);
  if (scan.has_normals()) scan.N = (scan.N * reg.transform.rotation.transpose()).eval();
  Landmarks key;
  for (const auto& [name, p] : landmarks.points)
    key.points[name] = reg.transform.apply(p.transpose()).transpose();
  // Few queries are asked of the scan (tens of thousands, against 200k triangles): the
  // faster build saves more than the queries lose.
  const ScanSurface surface(scan.V, scan.F, SurfaceBuild::few_queries);
  const ScanBoundary boundary = find_scan_boundary(surface);
  timer.done("register");

  // 3. Feature points: non-key from key by the two-point affine maps, back-projected onto
  // the scan along the front view. The registration landmarks (eyes, nose, mouth) must lie
  // on the scan; other key points (ears, jaw) may lie where a front-only scan has nothing.
  {
    Eigen::MatrixXd on_face(static_cast<Eigen::Index>(used.size()), 3);
    for (size_t i = 0; i < used.size(); ++i) on_face.row(static_cast<Eigen::Index>(i)) = key.points.at(used[i]).transpose();
    const ClosestPoints near = surface.closest_points(on_face);
    if (near.distances.minCoeff() > 0.01)
      throw InvalidInput(
          "fit: none of the " + std::to_string(used.size()) +
          " registration landmarks is on the scan (the nearest is " +
          mm(near.distances.minCoeff()) +
          " off after registration): place them on the face, in the scan's frame; a scan with "
          "no surface in front of the face cannot be fitted");
    for (size_t i = 0; i < used.size(); ++i)
      if (near.distances[static_cast<Eigen::Index>(i)] > 0.01)
        throw InvalidInput("fit: landmark '" + used[i] + "' is " + mm(near.distances[static_cast<Eigen::Index>(i)]) +
                           " from the scan surface after registration; place it on the face");
  }
  Eigen::MatrixXd targets = derive_feature_points(t, key);
  // Non-key points the landmarks give (placed by hand) are used as given, not derived;
  // like the derived ones they are then back-projected onto the scan.
  std::vector<int> non_key;
  for (const FeaturePoint& p : t.points) {
    if (p.key) continue;
    non_key.push_back(p.index);
    const auto given = key.points.find(p.name);
    if (given != key.points.end()) targets.row(p.index) = given->second.transpose();
  }
  // Only the facial points are back-projected along the front view: an ear, the scalp
  // behind it or the neck is not what the front view sees at its place (the ray's first
  // hit is the cheek or jaw in front of it, up to 2 cm away), and pulling an ear point there
  // folds the ear into the scalp.
  std::vector<int> seen;
  for (int index : non_key)
    if (is_facial(t.points[static_cast<size_t>(index)].region)) seen.push_back(index);
  Eigen::MatrixXd derived(static_cast<Eigen::Index>(seen.size()), 3);
  for (size_t i = 0; i < seen.size(); ++i) derived.row(static_cast<Eigen::Index>(i)) = targets.row(seen[i]);
  BackprojectOptions bo;
  bo.max_distance = 0.02;
  const Backprojection bp = backproject(derived, surface, bo);
  // Feature points whose target is on the scan (given key points, back-projected hits)
  // hold the non-rigid fit.
  std::vector<int> on_scan;
  for (const FeaturePoint& p : t.points)
    if (p.key && landmarks_in.points.count(p.name) && key.points.count(p.name)) on_scan.push_back(p.index);
  for (size_t i = 0; i < seen.size(); ++i) {
    if (!bp.hit[static_cast<Eigen::Index>(i)]) continue;
    targets.row(seen[i]) = bp.points.row(static_cast<Eigen::Index>(i));
    on_scan.push_back(seen[i]);
    ++report.feature_points_on_scan;
  }
  Eigen::MatrixXd centres = t.positions();
  Eigen::MatrixXd displacements = targets - centres;
  Eigen::VectorXi centre_region(centres.rows());
  const Eigen::VectorXi vertex_region = lip_regions(t);
  for (const FeaturePoint& p : t.points) centre_region[p.index] = vertex_region[p.vertex];
  if (!t.back_points.empty()) {
    const Eigen::MatrixXd back = back_of_head_points(t, targets, options.back_of_head_proportion);
    const Eigen::Index m = centres.rows();
    centres.conservativeResize(m + back.rows(), 3);
    displacements.conservativeResize(m + back.rows(), 3);
    centre_region.conservativeResize(m + back.rows());
    for (Eigen::Index i = 0; i < back.rows(); ++i) {
      centres.row(m + i) = t.back_points[static_cast<size_t>(i)].position.transpose();
      displacements.row(m + i) = back.row(i) - centres.row(m + i);
      centre_region[m + i] = kElsewhere;
    }
  }
  timer.done("feature_points");

  // 4. Rough fit: region-aware RBF (the lips ignore each other's feature points).
  Mesh rough = t.mesh;
  rough.V = deform_by_regions(t.mesh.V, vertex_region, centres, displacements, centre_region);
  rough.N.resize(0, 3);
  timer.done("rough_fit");

  // 5. Non-rigid closest-point fit of the rough fit (the template's own vertices): the
  // facial vertices are pulled onto the scan, the rest follows through the stiffness term;
  // the feature points on the scan hold their targets. On the subdivided mesh it costs
  // four times as much and leaves more folds for the fine fit to make.
  if (facial.size() == 0) facial = facial_mask(t);
  if (options.nonrigid) {
    Eigen::VectorXi constraint_vertices(static_cast<Eigen::Index>(on_scan.size()));
    Eigen::MatrixXd constraint_targets(constraint_vertices.size(), 3);
    for (size_t i = 0; i < on_scan.size(); ++i) {
      constraint_vertices[static_cast<Eigen::Index>(i)] = t.points[static_cast<size_t>(on_scan[i])].vertex;
      constraint_targets.row(static_cast<Eigen::Index>(i)) = targets.row(on_scan[i]);
    }
    const NonrigidFitResult nr = nonrigid_fit(rough, facial, surface, boundary, constraint_vertices,
                                              constraint_targets, options.nonrigid_options);
    rough.V = nr.V;
    report.nonrigid_matched = nr.n_matched;
    report.nonrigid_rejected_boundary = nr.n_rejected_boundary;
    report.nonrigid_rejected_normal = nr.n_rejected_normal;
    report.nonrigid_rejected_far = nr.n_rejected_far;
  }
  timer.done("nonrigid_fit");

  // 6. Subdivision, carrying the facial mask as a label.
  const SubdivisionResult sub = subdivide(rough, so, {}, facial);
  const Mesh& fitted = sub.mesh;
  timer.done("subdivide");

  // 7. Fine fit of the facial vertices onto the scan: the last millimetre, never onto the
  // triangles at the scan's holes and border.
  FineFitOptions ff;
  ff.mode = options.mode;
  ff.max_distance = options.max_fit_distance;
  ff.rejected_triangles = boundary.triangles;
  const FineFitResult fine = fine_fit(fitted, sub.labels, surface, ff);
  report.fine_fit_no_hit = fine.n_no_hit;
  report.fine_fit_too_far = fine.n_too_far;
  timer.done("fine_fit");

  // 8. Seam smoothing between fitted and unfitted vertices. Each further fine-fit pass
  // first carries the facial vertices left unmoved by the border's displacement field (it
  // brings them closer to the scan; only they are evaluated), then projects them; one
  // smoothing of the whole seam, from the positions before the fine fit, ends the stage.
  Eigen::MatrixXd V = fine.V;  // moved vertices on the scan, the rest as before the fine fit
  Eigen::VectorXi moved = fine.moved;
  Eigen::Index n_moved = fine.n_moved;
  // The facial key points the landmarks give are correspondences: their vertices go to
  // the landmark's closest point on the scan (so placement noise off the surface is not
  // kept), unless that point is farther than kPinDistance, or on the scan's border and
  // farther than kPinOnBorderDistance.
  std::vector<int> pinned_vertices;
  if (options.pin_key_points) {
    std::vector<int> pinned;
    for (int index : on_scan) {
      const FeaturePoint& p = t.points[static_cast<size_t>(index)];
      if (p.key && is_facial(p.region)) pinned.push_back(index);
    }
    Eigen::MatrixXd given(static_cast<Eigen::Index>(pinned.size()), 3);
    for (size_t i = 0; i < pinned.size(); ++i) given.row(static_cast<Eigen::Index>(i)) = targets.row(pinned[i]);
    const ClosestPoints near = surface.closest_points(given, kPinDistance);
    for (size_t i = 0; i < pinned.size(); ++i) {
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      if (near.triangles[k] < 0 || !(near.distances[k] <= kPinDistance)) continue;
      if (near.distances[k] > kPinOnBorderDistance &&
          on_scan_boundary(surface, boundary, near.triangles[k], near.barycentric.row(k).transpose()))
        continue;  // a landmark over a hole: its closest point is the hole's rim
      const int v = t.points[static_cast<size_t>(pinned[i])].vertex;
      V.row(v) = near.points.row(k);
      pinned_vertices.push_back(v);
      if (!moved[v]) {
        moved[v] = 1;
        ++n_moved;
      }
      ++report.key_points_pinned;
    }
  }
  const auto has_seam = [&] { return n_moved > 0 && n_moved < sub.mesh.V.rows(); };
  for (int pass = 1; pass < options.fine_fit_passes && has_seam(); ++pass) {
    SeamSmoothingOptions carry;
    carry.rings = 0;
    carry.max_centres = kCarryCentres;
    carry.followers = (sub.labels.array() == 1 && moved.array() == 0).cast<int>();
    if (carry.followers.sum() == 0) break;
    Mesh carried;
    carried.V = smooth_seam(sub.mesh.F, fitted.V, V, moved, carry).V;
    carried.F = sub.mesh.F;
    const FineFitResult more = fine_fit(carried, carry.followers, surface, ff);
    report.fine_fit_no_hit = more.n_no_hit;
    report.fine_fit_too_far = more.n_too_far;
    if (more.n_moved == 0) break;
    for (Eigen::Index v = 0; v < moved.size(); ++v)
      if (more.moved[v]) {
        moved[v] = 1;
        V.row(v) = more.V.row(v);
      }
    n_moved += more.n_moved;
  }
  if (has_seam()) V = smooth_seam(sub.mesh.F, fitted.V, V, moved).V;
  report.fine_fit_moved = n_moved;
  timer.done("seam_smoothing");

  // 9. Repair without changing the topology; the lip contours (mouth open) and the pinned
  // key points stay put.
  // First against the fit before the fine fit, so only the fine fit's folds are smoothed;
  // then against the subdivided generic (whose layout is clean) for what the first pass
  // cannot see: a face the fit had already turned part of the way and the fine fit turned
  // past 90 degrees. The eyelids are left alone there: a shut eye turns its lid over.
  RepairOptions rep;
  rep.locked = Eigen::VectorXi::Zero(V.rows());
  for (int v : t.lips.contour_upper) rep.locked[v] = 1;
  for (int v : t.lips.contour_lower) rep.locked[v] = 1;
  for (int v : pinned_vertices) rep.locked[v] = 1;
  const SubdivisionResult generic = generic_future.get();
  report.flipped_before_repair = flipped_faces(V, generic.mesh.V, sub.mesh.F).size();
  const RepairResult repaired = repair(V, sub.mesh.V, sub.mesh.F, rep);
  V = repaired.V;
  report.intersections_before_repair = repaired.intersections_before;
  report.intersections = repaired.intersections_after;
  report.flipped = flipped_faces(V, generic.mesh.V, sub.mesh.F).size();
  if (repaired.intersections_after > 0 || report.flipped > 0) {
    RepairOptions against_generic = rep;
    against_generic.intersections = repaired.intersecting_pairs;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if (generic.labels[v] == 1) against_generic.locked[v] = 1;
    const RepairResult again = repair(V, generic.mesh.V, sub.mesh.F, against_generic);
    V = again.V;
    report.intersections = again.intersections_after;
    report.flipped = again.flipped_after;
  }
  timer.done("repair");

  // 10. Measures, taken in generic space against the scan's BVH built once above, and
  // scaled into the output frame's units (a similarity scales every distance alike).
  result.mesh = sub.mesh;
  result.mesh.V = V;
  result.fitted = moved;
  const Similarity to_output = options.output_in_scan_frame ? reg.transform.inverse() : Similarity{};
  const double unit = to_output.scale;
  auto store = [unit](const DistanceStats& d, double& mean, double& p95, double& max) {
    mean = unit * d.mean;
    p95 = unit * d.p95;
    max = unit * d.max;
  };
  const ScanSurface result_surface(V, sub.mesh.F);
  store(distance_stats(point_distances(scan.V, result_surface)), report.scan_to_result_mean, report.scan_to_result_p95,
        report.scan_to_result_max);
  std::vector<Eigen::Index> fitted_ids;
  for (Eigen::Index v = 0; v < moved.size(); ++v)
    if (moved[v]) fitted_ids.push_back(v);
  if (!fitted_ids.empty()) {
    Eigen::MatrixXd P(static_cast<Eigen::Index>(fitted_ids.size()), 3);
    for (size_t i = 0; i < fitted_ids.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = V.row(fitted_ids[i]);
    store(distance_stats(point_distances(P, surface)), report.result_to_scan_mean, report.result_to_scan_p95,
          report.result_to_scan_max);
  }
  result.mesh.V = to_output.apply(V);
  for (const auto& [name, p] : landmarks_in.points) {
    if (!t.has_point(name)) continue;
    const int v = t.points[static_cast<size_t>(t.index_of(name))].vertex;
    Eigen::Vector3d given = p;
    if (!options.output_in_scan_frame) given = reg.transform.apply(p.transpose()).transpose();
    report.landmark_residuals.emplace_back(name, (result.mesh.V.row(v).transpose() - given).norm());
  }
  report.topology_identical = generic.mesh.F.rows() == result.mesh.F.rows() &&
                              generic.mesh.F.cols() == result.mesh.F.cols() && generic.mesh.F == result.mesh.F &&
                              generic.mesh.V.rows() == result.mesh.V.rows();
  report.result_vertices = result.mesh.V.rows();
  report.result_faces = result.mesh.F.rows();
  timer.done("measure");
  report.total_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

std::string report_json(const FitReport& r, int indent) {
  using Json = nlohmann::ordered_json;
  Json seconds = Json::object();
  for (const StageTime& s : r.seconds) seconds[s.stage] = s.seconds;
  Json residuals = Json::object();
  for (const auto& [name, d] : r.landmark_residuals) residuals[name] = d;
  const Json j = {
      {"seconds", seconds},
      {"total_seconds", r.total_seconds},
      {"scan_vertices", r.scan_vertices},
      {"scan_faces", r.scan_faces},
      {"scan_was_point_cloud", r.scan_was_point_cloud},
      {"holes_filled", r.holes_filled},
      {"cloud_points_used", r.cloud_points_used},
      {"registration", {{"scale", r.scan_to_generic.scale}, {"rms_generic_units", r.registration_rms}}},
      {"estimated_key_points", r.estimated_key_points},
      {"feature_points_on_scan", r.feature_points_on_scan},
      {"nonrigid_fit",
       {{"matched", r.nonrigid_matched},
        {"rejected_boundary", r.nonrigid_rejected_boundary},
        {"rejected_normal", r.nonrigid_rejected_normal},
        {"rejected_far", r.nonrigid_rejected_far}}},
      {"fine_fit", {{"moved", r.fine_fit_moved}, {"no_hit", r.fine_fit_no_hit}, {"too_far", r.fine_fit_too_far}}},
      {"key_points_pinned", r.key_points_pinned},
      {"vertices", r.result_vertices},
      {"faces", r.result_faces},
      {"scan_to_result", {{"mean", r.scan_to_result_mean}, {"p95", r.scan_to_result_p95}, {"max", r.scan_to_result_max}}},
      {"result_to_scan", {{"mean", r.result_to_scan_mean}, {"p95", r.result_to_scan_p95}, {"max", r.result_to_scan_max}}},
      {"self_intersections", {{"before_repair", r.intersections_before_repair}, {"after", r.intersections}}},
      {"flipped_triangles", {{"before_repair", r.flipped_before_repair}, {"after", r.flipped}}},
      {"landmark_residuals", residuals},
      {"topology_identical", r.topology_identical}};
  return j.dump(indent);
}

}  // namespace head_recon
