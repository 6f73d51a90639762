// The whole fit against ground truth. Complete heads of the ICT Face Model (MIT, USC ICT;
// read at run time from ../shared/bench/ict-facekit next to the repository, never part of
// it) are blended into new identities and expressions and scanned by the project's scan
// simulator (head_recon::simulate_scan, the one the validation uses): a front or an
// ear-to-ear rig of sensors 0.5 m away, a plane behind the jaw and a cut under the chin,
// the scan's own tessellation (isotropic remeshing to 0.5-2 mm edges), three holes, 0.1 mm
// of noise along the normals; then a random similarity transform. The untouched head is the
// truth. Each scan, a 200k-triangle one (0.5 mm edges) and a 100k-point cloud among them, is
// fitted by head_recon::fit_head at subdivision 1; the program prints seconds per stage, peak memory,
// distances to the scan and to the truth over the face, landmark errors, self-intersections,
// flips and topology, with the pipeline's targets marked met or MISSED, and the thesis's
// reported timing as the peer.
//
//   bench_fit [BENCH_DIR [REPO_DIR]] [--landmark-noise MM] [--save DIR] [--only LETTERS]
//             [--breakdown] [--fine-fit-mm MM] [--nonrigid-end-mm MM] [--anchor-weight W]
//             [--fine-fit-passes N] [--repeat N] [--set NAME=VALUE ...]
//
// BENCH_DIR defaults to <repo>/../shared/bench, the repository to the parent of the
// directory holding this program. --landmark-noise is the standard deviation of the
// placement noise of every landmark coordinate (default 0.5 mm). --save writes each scan,
// truth and result as OBJ and its landmarks as the project's landmark JSON to DIR; --only
// runs the cases whose names start with one of the letters (A-D, S, P); --breakdown prints
// scan->result and the flips per template vertex group; --fine-fit-mm and
// --nonrigid-end-mm override the fine fit's distance threshold and the non-rigid fit's
// last distance threshold, --anchor-weight its anchor weight, --fine-fit-passes the number
// of fine-fit passes; --set sets any field of head_recon::FitOptions by its path (e.g.
// --set nonrigid_fit.anchor_weight=0.5, --set nonrigid_fit.stiffness=200,80,30; repeatable,
// applied after the other flags; an unknown name lists the known ones). --repeat runs each fit N times (default 3) and reports the run of
// median total time; the runs must give the same head. Each case also prints what its
// truth allows: the key landmark of the truth farthest from the scan surface, among those
// away from the scan's outer border (a result on the scan is at least that far from it) and the truth's own faces turned over against the
// ICT neutral (a shut eye rolls its lid over). Without the benchmark data the program says
// so and exits 0.

#include <sys/resource.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

#include "head_recon/distance.h"
#include "head_recon/fill_holes.h"
#include "head_recon/head_template.h"
#include "head_recon/io.h"
#include "head_recon/landmarks.h"
#include "head_recon/mesh.h"
#include "head_recon/number_parse.h"
#include "head_recon/parallel.h"
#include "head_recon/pipeline.h"
#include "head_recon/registration.h"
#include "head_recon/repair.h"
#include "head_recon/scan_simulation.h"
#include "head_recon/scan_surface.h"
#include "head_recon/self_intersections.h"
#include "head_recon/subdivision.h"

namespace fs = std::filesystem;
using head_recon::Mesh;

namespace {

constexpr int kSkinVertices = 11248;  // ICT vertices 0..11247 are the outer skin
constexpr double kCm = 0.01;          // ICT units -> metres
constexpr double kThesisSeconds = 35.5;  // thesis Table 4.9, registration .. repairing

// Targets of the pipeline issue.
constexpr double kMeshSecondsTarget = 0.5;    // 200k-triangle scan -> head at subdivision 1
constexpr double kCloudSecondsTarget = 3.0;   // 100k-point cloud -> head
constexpr double kMemoryTargetMb = 1024.0;    // peak memory
constexpr double kMeanTargetMm = 0.2;         // scan -> result mean over the face
constexpr double kP95TargetMm = 1.0;          // scan -> result P95 over the face
constexpr double kLandmarkTargetMm = 2.0;     // key points vs the truth

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux reports kilobytes
}

// The ICT Face Model: the neutral head and the shapes, each a complete mesh of one topology.
struct Ict {
  Eigen::MatrixXd neutral;                        // all vertices, ICT units
  std::map<std::string, Eigen::MatrixXd> shapes;  // name -> all vertices
  Eigen::MatrixXi F;                              // skin faces (#F by 4, -1 pads triangles)
  std::array<int, 68> ibug{};                     // iBUG-68 vertex ids
};

Ict load_ict(const fs::path& dir) {
  Ict ict;
  const Mesh neutral = head_recon::load_mesh((dir / "generic_neutral_mesh.obj").string());
  if (neutral.V.rows() < kSkinVertices) throw std::runtime_error("ICT neutral mesh has too few vertices");
  ict.neutral = neutral.V;
  for (const char* name : {"identity000", "identity001", "identity002", "jawOpen", "mouthSmile_L", "mouthSmile_R",
                           "eyeBlink_L", "eyeBlink_R", "browInnerUp_L", "browInnerUp_R"}) {
    Mesh shape = head_recon::load_mesh((dir / (std::string(name) + ".obj")).string());
    if (shape.V.rows() != neutral.V.rows()) throw std::runtime_error(std::string("ICT ") + name + ": vertex count differs");
    ict.shapes[name] = std::move(shape.V);
  }
  std::vector<Eigen::Index> skin_faces;
  for (Eigen::Index f = 0; f < neutral.F.rows(); ++f) {
    bool skin = true;
    for (int k = 0; k < head_recon::face_size(neutral.F, f); ++k) skin = skin && neutral.F(f, k) < kSkinVertices;
    if (skin) skin_faces.push_back(f);
  }
  ict.F.resize(static_cast<Eigen::Index>(skin_faces.size()), 4);
  ict.F.setConstant(-1);
  for (std::size_t i = 0; i < skin_faces.size(); ++i)
    ict.F.row(static_cast<Eigen::Index>(i)).head(neutral.F.cols()) = neutral.F.row(skin_faces[i]);

  std::ifstream in(dir / "vertex_indices.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& ids = j.at("idx_to_landmark_verts");
  if (ids.size() != 68) throw std::runtime_error("vertex_indices.json: idx_to_landmark_verts is not 68 ids");
  for (int i = 0; i < 68; ++i) ict.ibug[static_cast<std::size_t>(i)] = ids.at(static_cast<std::size_t>(i)).get<int>();

  return ict;
}

// How a case's scan is made (head_recon::simulate_scan, in metres).
enum class Coverage {
  front,       // the front rig; a plane 15 mm behind iBUG 0/16 (the ears stay out), 20 mm under the chin
  ear_to_ear,  // the ear-to-ear rig; a plane 80 mm behind iBUG 0/16, a cut 50 mm under the chin
};

struct Case {
  std::string name;
  std::vector<std::pair<std::string, double>> weights;  // neutral + sum w (shape - neutral)
  unsigned seed = 1;
  Coverage coverage = Coverage::front;
  double edge_mm = 1.0;  // the scan's own tessellation (isotropic remeshing)
  bool point_cloud = false;
};

// A synthetic scan with its truth, both in the scan's (transformed) frame.
struct Synthetic {
  Mesh scan;
  Eigen::MatrixXd head;              // #skin by 3: the untouched head in its own frame (metres)
  Eigen::MatrixXd truth;             // #skin by 3: the untouched head
  Eigen::MatrixXi truth_F;           // skin faces
  std::vector<int> region;           // skin ids the scan covers (before the holes)
  Eigen::MatrixXd landmarks;         // 68 by 3, iBUG order, with placement noise
  head_recon::Similarity transform;  // metres of the head -> scan frame
  int holes = 0;
  double simulation_seconds = 0, remesh_seconds = 0;
};

Synthetic make_scan(const Ict& ict, const Case& c, double landmark_noise_mm) {
  std::mt19937_64 rng(c.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  // The head in metres: neutral + sum w (shape - neutral), skin only.
  Eigen::MatrixXd head = ict.neutral.topRows(kSkinVertices);
  for (const auto& [name, w] : c.weights) head += w * (ict.shapes.at(name).topRows(kSkinVertices) - ict.neutral.topRows(kSkinVertices));
  head *= kCm;
  auto lm = [&](int i) -> Eigen::RowVector3d { return head.row(ict.ibug[static_cast<std::size_t>(i)]); };

  // The scanner (scan_simulation.h): a rig 0.5 m from the middle of the face, each sensor
  // seeing what it meets at less than 80 degrees from the normal; a plane behind iBUG 0/16
  // and a cut under the chin; three holes (the right nostril, under the left eye, a drop-out
  // on the right forehead); its own tessellation; 0.1 mm of noise along the normals; a
  // 100k-point cloud for the cloud case.
  const bool ear_to_ear = c.coverage == Coverage::ear_to_ear;
  head_recon::ScanSimulationOptions o;
  o.sensor_directions = head_recon::scan_rig(ear_to_ear ? head_recon::ScanRig::ear_to_ear : head_recon::ScanRig::front);
  o.rig_centre = (0.5 * (lm(27) + lm(57))).transpose();
  o.sensor_distance = 0.5;
  o.crop_points.resize(2, 3);
  o.crop_normals.resize(2, 3);
  o.crop_points.row(0) << 0, 0, 0.5 * (lm(0)(2) + lm(16)(2)) - (ear_to_ear ? 0.08 : 0.015);
  o.crop_normals.row(0) << 0, 0, 1;
  o.crop_points.row(1) << 0, lm(8)(1) - (ear_to_ear ? 0.05 : 0.02), 0;
  o.crop_normals.row(1) << 0, 1, 0;
  o.hole_centres.resize(3, 3);
  o.hole_centres.row(0) = 0.5 * (lm(31) + lm(33)) + Eigen::RowVector3d(0, 0, -0.004);
  o.hole_centres.row(1) = 0.5 * (lm(46) + lm(47)) + Eigen::RowVector3d(0, -0.009, 0);
  o.hole_centres.row(2) = lm(19) + Eigen::RowVector3d(0, 0.018, 0);
  o.hole_radii = Eigen::Vector3d(0.003, 0.0035, 0.005);
  o.edge_length = c.edge_mm * 0.001;
  o.refine_levels = c.edge_mm < 1.0 ? 1 : 0;  // below 1 mm: remesh at twice the edge, then one Loop level
  o.noise = 0.0001;
  o.cloud_points = c.point_cloud ? 100000 : 0;
  o.seed = c.seed + 100;  // a stream of its own, not the one of the similarity and the landmarks
  head_recon::SimulatedScan simulated = head_recon::simulate_scan(head, ict.F, o);

  Synthetic s;
  s.scan = std::move(simulated.scan);
  s.region.assign(simulated.covered.data(), simulated.covered.data() + simulated.covered.size());
  s.holes = static_cast<int>(simulated.holes_punched);
  s.simulation_seconds = simulated.seconds;
  s.remesh_seconds = simulated.remesh_seconds;

  // Random similarity: any rotation, scale 0.8-1.25, translation up to 0.3 m per axis.
  Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
  q.normalize();
  s.transform.rotation = q.toRotationMatrix();
  s.transform.scale = 0.8 * std::pow(1.25 / 0.8, uniform(rng));
  s.transform.translation = Eigen::Vector3d(uniform(rng) - 0.5, uniform(rng) - 0.5, uniform(rng) - 0.5) * 0.6;
  s.scan.V = s.transform.apply(s.scan.V);
  if (s.scan.has_normals()) s.scan.N = s.scan.N * s.transform.rotation.transpose();
  s.head = head;
  s.truth = s.transform.apply(head);
  s.truth_F = ict.F;

  s.landmarks.resize(68, 3);
  const double sigma = landmark_noise_mm * 0.001 * s.transform.scale;
  for (int i = 0; i < 68; ++i) {
    s.landmarks.row(i) = s.truth.row(ict.ibug[static_cast<std::size_t>(i)]);
    for (int k = 0; k < 3; ++k) s.landmarks(i, k) += sigma * gauss(rng);
  }
  return s;
}

std::string write_ibug_json(const Eigen::MatrixXd& L) {
  const fs::path path = fs::temp_directory_path() / ("bench_fit_landmarks_" + std::to_string(getpid()) + ".json");
  std::ofstream out(path);
  out.precision(17);
  out << "[";
  for (Eigen::Index i = 0; i < L.rows(); ++i) out << (i ? ",\n " : "") << "[" << L(i, 0) << ", " << L(i, 1) << ", " << L(i, 2) << "]";
  out << "]\n";
  return path.string();
}

struct Stats {
  double mean = 0, p95 = 0, max = 0;
  Eigen::Index count = 0;
};

Stats mm_stats(const Eigen::VectorXd& d, double to_mm) {
  Stats s;
  if (d.size() == 0) return s;
  const head_recon::DistanceStats ds = head_recon::distance_stats(d);
  s.mean = ds.mean * to_mm;
  s.p95 = ds.p95 * to_mm;
  s.max = ds.max * to_mm;
  s.count = ds.count;
  return s;
}

// Distances (mm) of the points whose closest result face is facial (all its corners in
// the template's facial groups): "over the face".
Stats over_face(const Eigen::MatrixXd& points, const head_recon::ScanSurface& result, const Eigen::MatrixXi& F,
                const Eigen::VectorXi& facial, double to_mm) {
  const head_recon::ClosestPoints cp = result.closest_points(points);
  std::vector<double> kept;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const int f = result.face_of_triangle()[cp.triangles[i]];
    bool face = true;
    for (int k = 0; k < head_recon::face_size(F, f); ++k) face = face && facial[F(f, k)] == 1;
    if (face) kept.push_back(cp.distances[i]);
  }
  return mm_stats(Eigen::Map<Eigen::VectorXd>(kept.data(), static_cast<Eigen::Index>(kept.size())), to_mm);
}

struct Row {
  std::string name;
  bool cloud = false;
  Eigen::Index scan_vertices = 0, scan_triangles = 0;
  std::vector<head_recon::StageTime> stages;
  double total = 0, cpu = 0, comparable = 0, peak_mb = 0;
  Stats scan_to_result, truth_to_result;
  double landmark_mean = 0, landmark_max = 0;
  std::string landmark_worst;
  Eigen::Index intersections = 0, flips = 0, report_flips = 0;
  // What the truth itself allows: the farthest key landmark of the truth from the scan
  // surface (no result on the scan comes closer to it), and the truth's own faces turned
  // by more than 90 degrees against the ICT neutral (a shut eye rolls its lid over).
  double landmark_floor = 0;
  std::string landmark_floor_name;
  Eigen::Index truth_flips = 0;
  bool topology = false;
  Eigen::Index holes_filled = 0;
};

const char* verdict(bool met) { return met ? "met" : "MISSED"; }

// --set NAME=VALUE: any scalar (or list) field of head_recon::FitOptions by its C++ path.
// Numbers are read by the project's one number parser (number_parse.h): the whole text must be the number.
void parse_value(const std::string& text, double& out) {
  if (!head_recon::parse_double(text, out) || !std::isfinite(out)) throw std::invalid_argument("expected a number");
}
void parse_value(const std::string& text, int& out) {
  if (!head_recon::parse_integer(text, out)) throw std::invalid_argument("expected a whole number");
}
void parse_value(const std::string& text, long& out) {
  long long value = 0;
  if (!head_recon::parse_integer(text, value)) throw std::invalid_argument("expected a whole number");
  out = static_cast<long>(value);
}
void parse_value(const std::string& text, bool& out) {
  if (text == "true" || text == "1") out = true;
  else if (text == "false" || text == "0") out = false;
  else throw std::invalid_argument("expected true or false");
}
void parse_value(const std::string& text, std::vector<double>& out) {  // comma-separated
  out.clear();
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t end = std::min(text.find(',', begin), text.size());
    double value = 0;
    parse_value(text.substr(begin, end - begin), value);
    out.push_back(value);
    begin = end + 1;
  }
}

using Setter = std::function<void(head_recon::FitOptions&, const std::string&)>;

template <typename T>
std::pair<std::string, Setter> field(const std::string& name, T head_recon::FitOptions::*member) {
  return {name, [member](head_recon::FitOptions& o, const std::string& v) { parse_value(v, o.*member); }};
}

template <typename Group, typename T>
std::pair<std::string, Setter> field(const std::string& name, Group head_recon::FitOptions::*group, T Group::*member) {
  return {name, [group, member](head_recon::FitOptions& o, const std::string& v) { parse_value(v, (o.*group).*member); }};
}

const std::map<std::string, Setter>& fit_option_fields() {
  using O = head_recon::FitOptions;
  using head_recon::BackprojectOptions, head_recon::CloudCropOptions, head_recon::FillHolesOptions,
      head_recon::FineFitOptions, head_recon::NonrigidFitOptions, head_recon::PinOptions, head_recon::ReconstructOptions,
      head_recon::RegisterOptions, head_recon::RegistrationChecks, head_recon::RepairOptions,
      head_recon::SeamSmoothingOptions, head_recon::SubdivideOptions;
  static const std::map<std::string, Setter> fields = {
      field("subdivide.levels", &O::subdivide, &SubdivideOptions::levels),
      field("nonrigid", &O::nonrigid),
      field("fine_fit_passes", &O::fine_fit_passes),
      field("pin_key_points", &O::pin_key_points),
      field("back_of_head_proportion", &O::back_of_head_proportion),
      field("registration.allow_scale", &O::registration, &RegisterOptions::allow_scale),
      field("registration.collinear_tolerance", &O::registration, &RegisterOptions::collinear_tolerance),
      field("registration_checks.max_rms_fraction", &O::registration_checks, &RegistrationChecks::max_rms_fraction),
      field("registration_checks.units_factor", &O::registration_checks, &RegistrationChecks::units_factor),
      field("registration_checks.head_size_factor", &O::registration_checks, &RegistrationChecks::head_size_factor),
      field("registration_checks.max_landmark_distance", &O::registration_checks,
            &RegistrationChecks::max_landmark_distance),
      field("fill_holes.max_hole_edges", &O::fill_holes, &FillHolesOptions::max_hole_edges),
      field("fill_holes.keep_longest_loop_open", &O::fill_holes, &FillHolesOptions::keep_longest_loop_open),
      field("fill_holes.fair", &O::fill_holes, &FillHolesOptions::fair),
      field("fill_holes.refine", &O::fill_holes, &FillHolesOptions::refine),
      field("cloud_crop.margin", &O::cloud_crop, &CloudCropOptions::margin),
      field("cloud_crop.min_points", &O::cloud_crop, &CloudCropOptions::min_points),
      field("cloud_cell_edges", &O::cloud_cell_edges),
      field("reconstruct.depth", &O::reconstruct, &ReconstructOptions::depth),
      field("reconstruct.target_resolution", &O::reconstruct, &ReconstructOptions::target_resolution),
      field("reconstruct.cell_factor", &O::reconstruct, &ReconstructOptions::cell_factor),
      field("reconstruct.max_depth", &O::reconstruct, &ReconstructOptions::max_depth),
      field("reconstruct.density_trim_quantile", &O::reconstruct, &ReconstructOptions::density_trim_quantile),
      field("reconstruct.trim_distance", &O::reconstruct, &ReconstructOptions::trim_distance),
      field("reconstruct.merge_fraction", &O::reconstruct, &ReconstructOptions::merge_fraction),
      field("reconstruct.min_component_fraction", &O::reconstruct, &ReconstructOptions::min_component_fraction),
      field("reconstruct.normal_neighbours", &O::reconstruct, &ReconstructOptions::normal_neighbours),
      field("reconstruct.threads", &O::reconstruct, &ReconstructOptions::threads),
      field("backproject.max_distance", &O::backproject, &BackprojectOptions::max_distance),
      field("nonrigid_fit.stiffness", &O::nonrigid_fit, &NonrigidFitOptions::stiffness),
      field("nonrigid_fit.iterations_per_step", &O::nonrigid_fit, &NonrigidFitOptions::iterations_per_step),
      field("nonrigid_fit.max_distance_start", &O::nonrigid_fit, &NonrigidFitOptions::max_distance_start),
      field("nonrigid_fit.max_distance_end", &O::nonrigid_fit, &NonrigidFitOptions::max_distance_end),
      field("nonrigid_fit.max_normal_angle_deg", &O::nonrigid_fit, &NonrigidFitOptions::max_normal_angle_deg),
      field("nonrigid_fit.constraint_weight", &O::nonrigid_fit, &NonrigidFitOptions::constraint_weight),
      field("nonrigid_fit.anchor_weight", &O::nonrigid_fit, &NonrigidFitOptions::anchor_weight),
      field("nonrigid_fit.constraint_stiffness_ratio", &O::nonrigid_fit, &NonrigidFitOptions::constraint_stiffness_ratio),
      field("nonrigid_refine.stiffness", &O::nonrigid_refine, &NonrigidFitOptions::stiffness),
      field("nonrigid_refine.iterations_per_step", &O::nonrigid_refine, &NonrigidFitOptions::iterations_per_step),
      field("nonrigid_refine.constraint_stiffness_ratio", &O::nonrigid_refine,
            &NonrigidFitOptions::constraint_stiffness_ratio),
      field("fine_fit.max_distance", &O::fine_fit, &FineFitOptions::max_distance),
      field("fine_fit.max_normal_angle_deg", &O::fine_fit, &FineFitOptions::max_normal_angle_deg),
      field("fine_fit.smoothing_iterations", &O::fine_fit, &FineFitOptions::smoothing_iterations),
      field("pin.max_distance", &O::pin, &PinOptions::max_distance),
      field("pin.on_border_distance", &O::pin, &PinOptions::on_border_distance),
      field("pin.spread", &O::pin, &PinOptions::spread),
      field("pin.spread_min_radius", &O::pin, &PinOptions::spread_min_radius),
      field("pin.min_separation", &O::pin, &PinOptions::min_separation),
      field("seam_carry.rings", &O::seam_carry, &SeamSmoothingOptions::rings),
      field("seam_carry.iterations", &O::seam_carry, &SeamSmoothingOptions::iterations),
      field("seam_carry.max_centres", &O::seam_carry, &SeamSmoothingOptions::max_centres),
      field("seam_smoothing.rings", &O::seam_smoothing, &SeamSmoothingOptions::rings),
      field("seam_smoothing.iterations", &O::seam_smoothing, &SeamSmoothingOptions::iterations),
      field("seam_smoothing.max_centres", &O::seam_smoothing, &SeamSmoothingOptions::max_centres),
      field("repair.max_iterations", &O::repair, &RepairOptions::max_iterations),
      field("repair.rings", &O::repair, &RepairOptions::rings),
      field("repair.step", &O::repair, &RepairOptions::step),
  };
  return fields;
}

// Applies one NAME=VALUE of --set; throws std::invalid_argument naming the fields it knows.
void set_fit_option(head_recon::FitOptions& options, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  const std::string name = assignment.substr(0, eq);
  const auto& fields = fit_option_fields();
  const auto it = fields.find(name);
  if (eq == std::string::npos || it == fields.end()) {
    std::string known;
    for (const auto& [n, setter] : fields) known += " " + n;
    throw std::invalid_argument("--set " + assignment + ": expected NAME=VALUE with NAME one of" + known);
  }
  try {
    it->second(options, assignment.substr(eq + 1));
  } catch (const std::exception& e) {
    throw std::invalid_argument("--set " + assignment + ": not a value for " + name + " (" + e.what() + ")");
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> positional;
  double landmark_noise_mm = 0.5;
  std::string save_dir, only;
  bool breakdown = false;
  double fine_fit_mm = 0, nonrigid_end_mm = 0;  // 0: the pipeline's defaults
  double anchor_weight = -1;                     // negative: the pipeline's default
  int fine_fit_passes = 0;                       // 0: the pipeline's default
  int repeat = 3;
  std::vector<std::string> assignments;  // --set NAME=VALUE, applied in order after the flags above
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--landmark-noise" && i + 1 < argc) landmark_noise_mm = std::atof(argv[++i]);
    else if (a == "--save" && i + 1 < argc) save_dir = argv[++i];
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else if (a == "--breakdown") breakdown = true;
    else if (a == "--fine-fit-mm" && i + 1 < argc) fine_fit_mm = std::atof(argv[++i]);
    else if (a == "--nonrigid-end-mm" && i + 1 < argc) nonrigid_end_mm = std::atof(argv[++i]);
    else if (a == "--anchor-weight" && i + 1 < argc) anchor_weight = std::atof(argv[++i]);
    else if (a == "--fine-fit-passes" && i + 1 < argc) fine_fit_passes = std::atoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (a == "--set" && i + 1 < argc) assignments.push_back(argv[++i]);
    else positional.push_back(a);
  }
  const fs::path exe = fs::canonical("/proc/self/exe");
  const fs::path repo = positional.size() > 1 ? fs::path(positional[1]) : exe.parent_path().parent_path();
  const fs::path bench = positional.size() > 0 ? fs::path(positional[0]) : repo.parent_path() / "shared" / "bench";
  const fs::path ict_dir = bench / "ict-facekit";
  if (!fs::exists(ict_dir / "generic_neutral_mesh.obj")) {
    std::printf("benchmark data not found: %s (the ICT Face Model); nothing to measure\n", ict_dir.string().c_str());
    return 0;
  }
  try {
    const head_recon::HeadTemplate t = head_recon::load_template((repo / "blend_templates").string());
    const Ict ict = load_ict(ict_dir);

    head_recon::FitOptions options;
    options.subdivide.levels = 1;
    options.reconstruct.threads = 1;
    if (fine_fit_mm > 0) options.fine_fit.max_distance = fine_fit_mm * 0.001;
    if (nonrigid_end_mm > 0) options.nonrigid_fit.max_distance_end = nonrigid_end_mm * 0.001;
    if (anchor_weight >= 0) options.nonrigid_fit.anchor_weight = anchor_weight;
    if (fine_fit_passes > 0) options.fine_fit_passes = fine_fit_passes;
    for (const std::string& assignment : assignments) set_fit_option(options, assignment);
    const head_recon::SubdivideOptions so = options.subdivide;
    Eigen::VectorXi facial_mask = Eigen::VectorXi::Zero(t.mesh.V.rows());
    for (const char* group : {"face", "upper_lip", "lower_lip", "eyelids"}) {
      auto it = t.vertex_groups.find(group);
      if (it == t.vertex_groups.end()) continue;
      for (int v : it->second) facial_mask[v] = 1;
    }
    // The subdivided template with the facial mask as its labels and, for --breakdown, the
    // vertex group of every subdivided vertex (the group whose weight carried to it is
    // largest; "none" for vertices in no group).
    std::vector<std::string> group_names = {"none"};
    for (const auto& [name, ids] : t.vertex_groups) group_names.push_back(name);
    Eigen::MatrixXd group_weights = Eigen::MatrixXd::Zero(t.mesh.V.rows(), static_cast<Eigen::Index>(group_names.size()));
    group_weights.col(0).setConstant(0.5);
    for (std::size_t g = 1; g < group_names.size(); ++g)
      for (int v : t.vertex_groups.at(group_names[g])) group_weights(v, static_cast<Eigen::Index>(g)) = 1.0;
    const head_recon::SubdivisionResult reference = head_recon::subdivide(t.mesh, so, group_weights, facial_mask);
    const Eigen::MatrixXd& carried = reference.vertex_attributes;
    std::vector<int> vertex_group(static_cast<std::size_t>(carried.rows()));
    for (Eigen::Index v = 0; v < carried.rows(); ++v) carried.row(v).maxCoeff(&vertex_group[static_cast<std::size_t>(v)]);

    double load[3] = {0, 0, 0};
    getloadavg(load, 3);
    std::printf("bench_fit: ICT Face Model from %s; template %s (%lld vertices); subdivision %d; %u threads (load average %.1f); "
                "landmark placement noise %.2f mm per axis; scan noise 0.1 mm along the normal\n\n",
                ict_dir.string().c_str(), t.json_path.c_str(), static_cast<long long>(t.mesh.V.rows()),
                options.subdivide.levels, head_recon::worker_count(), load[0], landmark_noise_mm);

    const std::vector<Case> cases = {
        {"A id000 neutral", {{"identity000", 1.0}}, 11, Coverage::front, 1.0, false},
        {"B id001 smile", {{"identity001", 0.8}, {"mouthSmile_L", 0.7}, {"mouthSmile_R", 0.7}}, 12, Coverage::ear_to_ear,
         1.5, false},
        {"C id002 jaw+brows", {{"identity002", 1.0}, {"jawOpen", 0.3}, {"browInnerUp_L", 0.6}, {"browInnerUp_R", 0.6}}, 13,
         Coverage::front, 2.0, false},
        {"D mix, L eye shut", {{"identity000", -0.5}, {"identity002", 0.6}, {"eyeBlink_L", 1.0}}, 14, Coverage::front,
         1.0, false},
        {"S 200k-tri (A, 0.85 mm)", {{"identity000", 1.0}}, 15, Coverage::front, 0.85, false},
        {"P 100k points (B)", {{"identity001", 0.8}, {"mouthSmile_L", 0.7}, {"mouthSmile_R", 0.7}}, 16,
         Coverage::ear_to_ear, 1.5, true},
    };

    const Eigen::MatrixXd neutral = kCm * ict.neutral.topRows(kSkinVertices);
    std::vector<Row> rows;
    for (const Case& c : cases) {
      if (!only.empty() && only.find(c.name[0]) == std::string::npos) continue;
      const Synthetic s = make_scan(ict, c, landmark_noise_mm);
      const std::string lm_path = write_ibug_json(s.landmarks);
      const head_recon::Landmarks landmarks = head_recon::load_landmarks(lm_path, t);
      fs::remove(lm_path);

      // The fit runs `repeat` times; the run of median total time is reported (the
      // machine's timing noise is larger than most stages), the others must agree with it.
      std::vector<std::pair<head_recon::FitResult, double>> runs;
      for (int k = 0; k < repeat; ++k) {
        const std::clock_t cpu_start = std::clock();
        head_recon::FitResult run = head_recon::fit_head(s.scan, landmarks, t, options);
        runs.emplace_back(std::move(run), static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC);
      }
      for (const auto& run : runs)
        if (run.first.mesh.V != runs.front().first.mesh.V)
          throw std::runtime_error(c.name + ": repeated fits of one scan differ");
      std::sort(runs.begin(), runs.end(), [](const auto& a, const auto& b) {
        return a.first.report.total_seconds < b.first.report.total_seconds;
      });
      const head_recon::FitResult& fit = runs[runs.size() / 2].first;
      const double cpu = runs[runs.size() / 2].second;
      const head_recon::FitReport& r = fit.report;
      Row row;
      row.name = c.name;
      row.cloud = c.point_cloud;
      row.peak_mb = peak_rss_mb();
      row.scan_vertices = s.scan.V.rows();
      row.scan_triangles = c.point_cloud ? 0 : head_recon::triangulate(s.scan.F).rows();
      row.stages = r.seconds;
      row.total = r.total_seconds;
      row.cpu = cpu;
      for (const auto& st : r.seconds)
        if (st.stage != "fill_holes" && st.stage != "reconstruct" && st.stage != "measure") row.comparable += st.seconds;
      row.holes_filled = r.holes_filled;

      const double to_mm = 1000.0 / s.transform.scale;
      const head_recon::ScanSurface result_surface(fit.mesh.V, fit.mesh.F);
      row.scan_to_result = over_face(s.scan.V, result_surface, fit.mesh.F, reference.labels, to_mm);
      Eigen::MatrixXd region(static_cast<Eigen::Index>(s.region.size()), 3);
      for (std::size_t i = 0; i < s.region.size(); ++i) region.row(static_cast<Eigen::Index>(i)) = s.truth.row(s.region[i]);
      row.truth_to_result = over_face(region, result_surface, fit.mesh.F, reference.labels, to_mm);

      std::vector<Eigen::RowVector3d> truth_points;
      std::vector<std::string> names;
      for (const head_recon::FeaturePoint& p : t.points) {
        if (!p.key || p.ibug68 < 0) continue;
        const Eigen::RowVector3d truth_point = s.truth.row(ict.ibug[static_cast<std::size_t>(p.ibug68)]);
        const double d = (fit.mesh.V.row(p.vertex) - truth_point).norm() * to_mm;
        row.landmark_mean += d;
        truth_points.push_back(truth_point);
        names.push_back(p.name);
        if (d > row.landmark_max) row.landmark_max = d, row.landmark_worst = p.name;
      }
      const int n_landmarks = static_cast<int>(names.size());
      if (n_landmarks) row.landmark_mean /= n_landmarks;
      {
        Eigen::MatrixXd truth_landmarks(n_landmarks, 3);
        for (int i = 0; i < n_landmarks; ++i) truth_landmarks.row(i) = truth_points[static_cast<std::size_t>(i)];
        // Only the landmarks over the scan: one whose closest scan point touches the outer
        // border (beyond the crop) is no floor; for a cloud, those within 5 mm.
        Eigen::VectorXd off(n_landmarks);
        if (c.point_cloud) {
          for (Eigen::Index i = 0; i < n_landmarks; ++i)
            off[i] = (s.scan.V.rowwise() - truth_landmarks.row(i)).rowwise().norm().minCoeff();
          off = (off.array() * to_mm <= 5.0).select(off, 0.0);
        } else {
          const head_recon::ScanSurface scan_surface(s.scan.V, s.scan.F);
          const head_recon::ClosestPoints near = scan_surface.closest_points(truth_landmarks);
          std::vector<char> crop(static_cast<std::size_t>(s.scan.V.rows()), 0);
          std::vector<std::vector<int>> loops = head_recon::boundary_loops(s.scan);
          if (!loops.empty()) {
            const auto outer = std::max_element(loops.begin(), loops.end(),
                                                [](const auto& a, const auto& b) { return a.size() < b.size(); });
            for (int v : *outer) crop[static_cast<std::size_t>(v)] = 1;
          }
          off = near.distances;
          for (Eigen::Index i = 0; i < n_landmarks; ++i)
            for (int k = 0; k < 3; ++k)
              if (crop[static_cast<std::size_t>(scan_surface.triangles()(near.triangles[i], k))]) off[i] = 0.0;
        }
        Eigen::Index worst = 0;
        row.landmark_floor = n_landmarks ? off.maxCoeff(&worst) * to_mm : 0.0;
        if (n_landmarks) row.landmark_floor_name = names[static_cast<std::size_t>(worst)];
        row.truth_flips = head_recon::flipped_faces(s.head, neutral, s.truth_F).size();
      }

      row.intersections = static_cast<Eigen::Index>(head_recon::self_intersections(fit.mesh.V, fit.mesh.F).size());
      const Eigen::MatrixXd in_generic = r.scan_to_generic.apply(fit.mesh.V);
      const Eigen::VectorXi flipped = head_recon::flipped_faces(in_generic, reference.mesh.V, fit.mesh.F);
      row.flips = flipped.size();
      if (breakdown) {
        // Where the error is: scan -> result per vertex group of the closest result face's
        // first corner, and the flipped faces per group.
        const head_recon::ClosestPoints cp = result_surface.closest_points(s.scan.V);
        std::vector<std::vector<double>> per_group(group_names.size());
        for (Eigen::Index i = 0; i < s.scan.V.rows(); ++i) {
          const int f = result_surface.face_of_triangle()[cp.triangles[i]];
          per_group[static_cast<std::size_t>(vertex_group[fit.mesh.F(f, 0)])].push_back(cp.distances[i] * to_mm);
        }
        std::vector<int> flips_per_group(group_names.size(), 0);
        for (Eigen::Index k = 0; k < flipped.size(); ++k) ++flips_per_group[static_cast<std::size_t>(vertex_group[fit.mesh.F(flipped[k], 0)])];
        std::printf("  scan->result by group of the closest result face (mm):");
        for (std::size_t g = 0; g < group_names.size(); ++g) {
          if (per_group[g].empty() && flips_per_group[g] == 0) continue;
          Stats st;
          if (!per_group[g].empty()) st = mm_stats(Eigen::Map<Eigen::VectorXd>(per_group[g].data(), static_cast<Eigen::Index>(per_group[g].size())), 1.0);
          const long long over2 = std::count_if(per_group[g].begin(), per_group[g].end(), [](double d) { return d > 2.0; });
          std::printf("\n    %-10s %6lld pts mean %6.3f P95 %6.3f max %6.2f, >2 mm %5lld | flips %d", group_names[g].c_str(),
                      static_cast<long long>(per_group[g].size()), st.mean, st.p95, st.max, over2, flips_per_group[g]);
        }
        std::printf("\n");
        // Front-view map (generic frame, 1 cm cells, x left to right as seen, y top down) of
        // the mean scan->result distance: ' ' no scan, '.' < 0.2 mm, ':' < 0.5, 'o' < 1,
        // 'O' < 2, '#' >= 2 mm; then the same seen from the left side (z across).
        const Eigen::MatrixXd G = r.scan_to_generic.apply(s.scan.V);
        // Views 2 and 3: the same, only the points counted "over the face".
        for (int view = 0; view < 4; ++view) {
          constexpr int kCols = 24, kRows = 30;
          std::vector<double> sum(kCols * kRows, 0.0);
          std::vector<int> count(kCols * kRows, 0);
          for (Eigen::Index i = 0; i < G.rows(); ++i) {
            if (view >= 2) {
              const int f = result_surface.face_of_triangle()[cp.triangles[i]];
              bool face = true;
              for (int k = 0; k < head_recon::face_size(fit.mesh.F, f); ++k) face = face && reference.labels[fit.mesh.F(f, k)] == 1;
              if (!face) continue;
            }
            const double across = view % 2 == 0 ? -G(i, 0) : -G(i, 2);
            const int c = static_cast<int>(std::floor((across + 0.12) / 0.01)), rr = static_cast<int>(std::floor((0.13 - G(i, 1)) / 0.01));
            if (c < 0 || c >= kCols || rr < 0 || rr >= kRows) continue;
            sum[static_cast<std::size_t>(rr * kCols + c)] += cp.distances[i] * to_mm;
            ++count[static_cast<std::size_t>(rr * kCols + c)];
          }
          std::printf("  %s view%s, mean scan->result per 1 cm cell (x from -12 cm, y from +13 cm down):\n",
                      view % 2 == 0 ? "front" : "side", view >= 2 ? " (points over the face only)" : "");
          for (int rr = 0; rr < kRows; ++rr) {
            std::printf("    |");
            for (int c = 0; c < kCols; ++c) {
              const int n = count[static_cast<std::size_t>(rr * kCols + c)];
              const double m = n ? sum[static_cast<std::size_t>(rr * kCols + c)] / n : 0;
              std::printf("%c", n == 0 ? ' ' : m < 0.2 ? '.' : m < 0.5 ? ':' : m < 1 ? 'o' : m < 2 ? 'O' : '#');
            }
            std::printf("|\n");
          }
        }
      }
      row.report_flips = r.flipped;
      row.topology = r.topology_identical && fit.mesh.V.rows() == reference.mesh.V.rows() &&
                     fit.mesh.F == reference.mesh.F && fit.mesh.FUV == reference.mesh.FUV && fit.mesh.UV == reference.mesh.UV;

      if (!save_dir.empty()) {
        fs::create_directories(save_dir);
        const std::string stem = (fs::path(save_dir) / ("case_" + std::string(1, c.name[0]))).string();
        head_recon::save_mesh(stem + (c.point_cloud ? "_scan.ply" : "_scan.obj"), s.scan);
        Mesh truth;
        truth.V = s.truth;
        truth.F = s.truth_F;
        head_recon::save_mesh(stem + "_truth.obj", truth);
        head_recon::save_mesh(stem + "_result.obj", fit.mesh);
        head_recon::save_landmarks(stem + "_landmarks.json", landmarks);
      }

      std::printf("%s: %s %lld vertices%s (%s rig, %.2f mm edges; simulated in %.2f s, remeshing %.2f s), "
                  "%d holes punched, scale %.3f; %lld holes filled, "
                  "non-rigid fit matched %lld (rejected: boundary %lld, normal %lld, far %lld), "
                  "fine fit moved %lld (no hit %lld, too far %lld)\n  seconds:",
                  c.name.c_str(), c.point_cloud ? "point cloud" : "mesh", static_cast<long long>(row.scan_vertices),
                  c.point_cloud ? "" : (" / " + std::to_string(row.scan_triangles) + " triangles").c_str(),
                  c.coverage == Coverage::front ? "front" : "ear-to-ear", c.edge_mm, s.simulation_seconds,
                  s.remesh_seconds, s.holes, s.transform.scale, static_cast<long long>(r.holes_filled), static_cast<long long>(r.nonrigid_matched),
                  static_cast<long long>(r.nonrigid_rejected_boundary), static_cast<long long>(r.nonrigid_rejected_normal),
                  static_cast<long long>(r.nonrigid_rejected_far), static_cast<long long>(r.fine_fit_moved),
                  static_cast<long long>(r.fine_fit_no_hit), static_cast<long long>(r.fine_fit_too_far));
      for (const auto& st : r.seconds) std::printf(" %s %.3f", st.stage.c_str(), st.seconds);
      std::printf("  | total %.3f (processor time of all threads %.3f)\n", r.total_seconds, cpu);
      std::printf("  scan->result (face, %lld pts) mean %.3f P95 %.3f max %.3f mm | truth->result (face, %lld pts) "
                  "mean %.3f P95 %.3f max %.3f mm\n",
                  static_cast<long long>(row.scan_to_result.count), row.scan_to_result.mean, row.scan_to_result.p95,
                  row.scan_to_result.max, static_cast<long long>(row.truth_to_result.count), row.truth_to_result.mean,
                  row.truth_to_result.p95, row.truth_to_result.max);
      std::printf("  pipeline's own report (whole scan): scan->result mean %.3f P95 %.3f max %.3f mm, "
                  "registration RMS %.2f mm (generic)\n",
                  r.scan_to_result_mean * to_mm, r.scan_to_result_p95 * to_mm, r.scan_to_result_max * to_mm,
                  r.registration_rms * 1000);
      std::printf("  key landmarks vs truth (%d): mean %.2f max %.2f mm (%s) | self-intersections %lld | flips %lld "
                  "(pipeline's count %lld) | topology %s | peak RSS %.0f MB\n",
                  n_landmarks, row.landmark_mean, row.landmark_max, row.landmark_worst.c_str(),
                  static_cast<long long>(row.intersections), static_cast<long long>(row.flips),
                  static_cast<long long>(row.report_flips), row.topology ? "identical" : "DIFFERENT", row.peak_mb);
      std::printf("  the truth itself: key landmark farthest from the scan %.2f mm (%s); faces turned over "
                  "against the ICT neutral %lld\n\n",
                  row.landmark_floor, row.landmark_floor_name.c_str(), static_cast<long long>(row.truth_flips));
      rows.push_back(row);
    }

    // Summary with the targets.
    std::printf("%-24s %9s %7s %7s %7s | %-20s | %-20s | %-11s | %3s %5s %4s\n", "case", "scan", "total s", "cpu s", "peak MB",
                "scan->res mean/P95/max", "truth->res mean/P95/max", "landmk mean/max", "SI", "flips", "topo");
    for (const Row& row : rows) {
      char scan[32];
      if (row.cloud) std::snprintf(scan, sizeof scan, "%lldk pts", static_cast<long long>(row.scan_vertices / 1000));
      else std::snprintf(scan, sizeof scan, "%lldk tri", static_cast<long long>((row.scan_triangles + 500) / 1000));
      std::printf("%-24s %9s %7.3f %7.3f %7.0f | %5.3f %5.3f %6.2f mm | %5.3f %5.3f %6.2f mm | %4.2f %4.2f mm | %3lld %5lld %4s\n",
                  row.name.c_str(), scan, row.total, row.cpu, row.peak_mb, row.scan_to_result.mean, row.scan_to_result.p95,
                  row.scan_to_result.max, row.truth_to_result.mean, row.truth_to_result.p95, row.truth_to_result.max,
                  row.landmark_mean, row.landmark_max, static_cast<long long>(row.intersections),
                  static_cast<long long>(row.flips), row.topology ? "same" : "DIFF");
    }

    std::printf("\ntargets\n");
    const Row* speed = nullptr;
    const Row* cloud = nullptr;
    for (const Row& row : rows) {
      if (row.cloud) cloud = &row;
      else if (row.scan_triangles >= 150000) speed = &row;
    }
    if (speed)
      std::printf("  %-46s %8.3f s  (%lld triangles; processor time %.3f s)  %s\n",
                  "<= 0.5 s: 200k-triangle scan -> head, subdiv 1", speed->total,
                  static_cast<long long>(speed->scan_triangles), speed->cpu, verdict(speed->total <= kMeshSecondsTarget));
    if (cloud)
      std::printf("  %-46s %8.3f s  (1 Poisson thread; processor time %.3f s)  %s\n", "<= 3 s: 100k-point cloud -> head",
                  cloud->total, cloud->cpu, verdict(cloud->total <= kCloudSecondsTarget));
    double peak = 0;
    for (const Row& row : rows) peak = std::max(peak, row.peak_mb);
    std::printf("  %-46s %8.0f MB (whole run)  %s\n", "<= 1 GB peak memory", peak, verdict(peak <= kMemoryTargetMb));
    std::printf("  %-24s", "per case:");
    for (const Row& row : rows) std::printf(" %-14.14s", row.name.c_str());
    std::printf("\n  %-24s", "scan->res mean <= 0.2 mm");
    for (const Row& row : rows) std::printf(" %5.3f %-8s", row.scan_to_result.mean, verdict(row.scan_to_result.mean <= kMeanTargetMm));
    std::printf("\n  %-24s", "scan->res P95 <= 1 mm");
    for (const Row& row : rows) std::printf(" %5.3f %-8s", row.scan_to_result.p95, verdict(row.scan_to_result.p95 <= kP95TargetMm));
    std::printf("\n  %-24s", "landmarks <= 2 mm (max)");
    for (const Row& row : rows) std::printf(" %5.2f %-8s", row.landmark_max, verdict(row.landmark_max <= kLandmarkTargetMm));
    std::printf("\n  %-24s", "  truth off the scan");
    for (const Row& row : rows) std::printf(" %5.2f %-8s", row.landmark_floor, "");
    std::printf("\n  %-24s", "0 self-intersections");
    for (const Row& row : rows) std::printf(" %5lld %-8s", static_cast<long long>(row.intersections), verdict(row.intersections == 0));
    std::printf("\n  %-24s", "0 flips (vs generic)");
    for (const Row& row : rows) std::printf(" %5lld %-8s", static_cast<long long>(row.flips), verdict(row.flips == 0));
    std::printf("\n  %-24s", "  pipeline's flip count");
    for (const Row& row : rows) std::printf(" %5lld %-8s", static_cast<long long>(row.report_flips), verdict(row.report_flips == 0));
    std::printf("\n  %-24s", "  truth's own flips");
    for (const Row& row : rows) std::printf(" %5lld %-8s", static_cast<long long>(row.truth_flips), "");
    std::printf("\n  %-24s", "topology identical");
    for (const Row& row : rows) std::printf(" %5s %-8s", row.topology ? "yes" : "no", verdict(row.topology));
    std::printf("\n");

    if (speed) {
      std::printf("\npeer: thesis Table 4.9, registration through mesh repairing, %.1f s (scans of 163k-214k faces, "
                  "i7 2.67 GHz, quoted); head_recon same stages on %lld triangles %.3f s: %.0fx faster\n",
                  kThesisSeconds, static_cast<long long>(speed->scan_triangles), speed->comparable,
                  kThesisSeconds / speed->comparable);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fit: %s\n", e.what());
    return 1;
  }
  return 0;
}
