#include "head_recon/pipeline.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <utility>

#include <nlohmann/json.hpp>

#include "head_recon/exceptions.h"
#include "head_recon/landmarks.h"

namespace head_recon {
namespace {

using Clock = std::chrono::steady_clock;

/// Stages fit_head times, for the progress fraction.
constexpr int kStageCount = 10;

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

}  // namespace

FitResult fit_head(const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t, const FitOptions& options) {
  const auto start = Clock::now();
  FitState state;
  StageTimer timer(state.report, options);
  check_fit_options(options);
  // The subdivided generic depends on the template alone: it is built on a second thread
  // while the scan is prepared.
  std::future<SubdivisionResult> generic =
      std::async(std::launch::async, [&t, subdivide = options.subdivide] { return subdivide_generic(t, subdivide); });
  // The similarity needs the landmarks only; it is found first so the scan's size can be
  // checked, and a point cloud's reconstruction resolution chosen, in generic units.
  // Hostile or mistaken input stops here, before any expensive stage.
  validate_mesh(scan, "scan");
  check_extent(scan, "scan");
  check_landmark_layout(landmarks, t);
  register_landmarks(state, scan, landmarks, t, options);
  prepare_surface(state, scan, t, options);
  timer.done(scan.is_point_cloud() ? "reconstruct" : "fill_holes");
  place_scan(state);
  timer.done("register");
  place_feature_points(state, t, options);
  timer.done("feature_points");
  fit_rough(state, t, options);
  timer.done("rough_fit");
  // On the template's own vertices: on the subdivided mesh it costs four times as much and
  // leaves more folds for the fine fit to make.
  fit_nonrigid(state, t, options);
  timer.done("nonrigid_fit");
  subdivide_fit(state, t, options);
  timer.done("subdivide");
  refine_nonrigid(state, t, options);
  fit_fine(state, options);
  timer.done("fine_fit");
  pin_key_points(state, t, options);
  smooth_fit_seam(state, options);
  state.generic = generic.get();
  carry_rigid_groups(state, t, options);
  timer.done("seam_smoothing");
  repair_fit(state, t, options);
  timer.done("repair");
  measure_fit(state, t, options);
  timer.done("measure");
  FitResult result{std::move(state.output), std::move(state.moved), std::move(state.report)};
  result.report.total_seconds = std::chrono::duration<double>(Clock::now() - start).count();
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
      {"scan_decimated", {{"from_triangles", r.scan_decimated_from}, {"cell", r.decimation_cell}}},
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
      {"scan_unfollowed",
       {{"count", r.scan_unfollowed}, {"of", r.scan_points_measured}, {"distance", r.unfollowed_distance}}},
      {"self_intersections", {{"before_repair", r.intersections_before_repair}, {"after", r.intersections}}},
      {"flipped_triangles", {{"before_repair", r.flipped_before_repair}, {"after", r.flipped}}},
      {"landmark_residuals", residuals},
      {"topology_identical", r.topology_identical}};
  return j.dump(indent);
}

}  // namespace head_recon
