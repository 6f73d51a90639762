// `head-recon fit` on bad input, run as a separate process: every case either works (exit
// 0) or exits 2 with one line on stderr that names the problem. The scans are front range
// scans (their own tessellation) of the template deformed into another person, in
// millimetres and an unknown pose, like samples/make_sample.py's face_scan.ply.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/head_template.h"
#include "head_recon/io.h"
#include "head_recon/registration.h"
#include "head_recon/scan_surface.h"
#include "helpers/cli.h"
#include "helpers/meshes.h"
#include "helpers/synthetic_scan.h"

using namespace head_recon;
using test::CliResult;
using test::expect_bad_input;
using test::run_cli;
using test::another_person;
using test::generic;
using test::range_scan;

namespace {

using Json = nlohmann::json;
using Points = std::map<std::string, Eigen::Vector3d>;

/// The person of another_person() and its key landmarks, in generic space (metres).
struct Person {
  Eigen::MatrixXd V;
  ScanSurface surface;
  Points key;  ///< the key points a user places on a front scan
};

const Person& person() {
  static const Person p = [] {
    const HeadTemplate& t = generic();
    Eigen::MatrixXd V = another_person(t);
    ScanSurface surface(V, t.mesh.F);
    Points key;
    for (const FeaturePoint& f : t.points)
      if (f.key && std::abs(V(f.vertex, 0)) < 0.07) key[f.name] = V.row(f.vertex).transpose();
    return Person{std::move(V), std::move(surface), std::move(key)};
  }();
  return p;
}

/// Generic space -> the scanner's frame, `metres_per_unit` metres a unit, in another pose.
Similarity scanner_frame(double metres_per_unit) {
  Similarity s;
  s.scale = 1.0 / metres_per_unit;
  s.rotation =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, -0.2).normalized()).toRotationMatrix();
  s.translation = Eigen::Vector3d(40, -250, 380) * (0.001 / metres_per_unit);
  return s;
}

std::string write_scan(Mesh scan, const Similarity& frame) {
  scan.V = frame.apply(scan.V);
  const std::string path = test::temp_path(".ply");
  save_mesh(path, scan);
  return path;
}

Json point_json(const Eigen::Vector3d& p) { return Json::array({p.x(), p.y(), p.z()}); }

/// A head_recon landmark file; `units` is left out when empty.
std::string write_landmarks(const Points& points, const Similarity& frame,
                            const std::string& units) {
  Json j = {{"format", "head_recon.landmarks"}, {"version", 1}, {"points", Json::object()}};
  if (!units.empty()) j["units"] = units;
  for (const auto& [name, p] : points)
    j["points"][name] = point_json(frame.apply(p.transpose()).transpose());
  return test::write_text(".json", j.dump(2));
}

const Mesh& front_scan() {
  static const Mesh scan = range_scan(person().surface, 0.0015, true);
  return scan;
}

/// The sample: the front scan and its landmarks, both in millimetres.
const std::pair<std::string, std::string>& sample_files() {
  static const std::pair<std::string, std::string> files = {
      write_scan(front_scan(), scanner_frame(0.001)),
      write_landmarks(person().key, scanner_frame(0.001), "mm")};
  return files;
}

CliResult fit(const std::string& scan, const std::string& landmarks,
              const std::string& extra = "") {
  return run_cli("fit --scan " + scan + " --landmarks " + landmarks + " --out " +
                 test::temp_path(".obj") + " " + extra);
}

/// Vertex count of one Catmull-Clark level: a vertex per vertex, edge and face.
Eigen::Index catmull_clark_vertices(const Mesh& m) {
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const int n = m.F.cols() == 4 && m.F(f, 3) >= 0 ? 4 : 3;
    for (int k = 0; k < n; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % n);
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  }
  return m.V.rows() + static_cast<Eigen::Index>(edges.size()) + m.F.rows();
}

}  // namespace

TEST(FitCli, SampleFitsWithTheSubdividedTemplatesTopology) {
  const auto& [scan, landmarks] = sample_files();
  const std::string report = test::temp_path(".json");
  const CliResult r = fit(scan, landmarks, "--subdiv 1 --report " + report);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = Json::parse(test::slurp(report));
  ASSERT_EQ(generic().mesh.F.cols(), 4);  // a quad generic: one Catmull-Clark level
  EXPECT_TRUE(j["topology_identical"].get<bool>());
  EXPECT_EQ(j["vertices"].get<Eigen::Index>(), catmull_clark_vertices(generic().mesh));
  EXPECT_EQ(j["faces"].get<Eigen::Index>(), 4 * generic().mesh.F.rows());
  EXPECT_NEAR(j["registration"]["scale"].get<double>(), 0.001, 0.0002);
  EXPECT_GT(j["fine_fit"]["moved"].get<long long>(), 1000);
  std::printf("  sample fit: %.2f s, peak memory %.0f MiB\n", r.seconds, r.max_rss_mib);
}

TEST(FitCli, KeepGenericLeavesThoseGroupsAsTheGeneric) {
  const auto& [scan, landmarks] = sample_files();
  const std::string all = test::temp_path(".obj"), kept = test::temp_path(".obj");
  ASSERT_EQ(run_cli("fit --scan " + scan + " --landmarks " + landmarks + " --out " + all + " --generic-frame").code, 0);
  const CliResult r = run_cli("fit --scan " + scan + " --landmarks " + landmarks + " --out " + kept +
                              " --generic-frame --keep-generic scalp,neck");
  ASSERT_EQ(r.code, 0) << r.err;
  // The scan covers some scalp (the forehead's upper part): kept as the generic, the
  // result there differs.
  const Mesh a = load_mesh(all), b = load_mesh(kept);
  ASSERT_EQ(a.V.rows(), b.V.rows());
  EXPECT_GT((a.V - b.V).rowwise().norm().maxCoeff(), 1e-4);
  expect_bad_input(fit(scan, landmarks, "--keep-generic hair"), "'hair', which is not a vertex group");
  expect_bad_input(fit(scan, landmarks, "--keep-generic ,"), "--keep-generic needs vertex group names");
}

TEST(FitCli, NoLandmarks) {
  const std::string empty = write_landmarks({}, scanner_frame(0.001), "mm");
  expect_bad_input(fit(sample_files().first, empty), "no landmarks");
}

TEST(FitCli, LandmarksFarOffTheSurface) {
  const Similarity mm = scanner_frame(0.001);
  // The whole set 5 cm in front of the face.
  Points floating = person().key;
  for (auto& [name, p] : floating) p.z() += 0.05;
  expect_bad_input(fit(sample_files().first, write_landmarks(floating, mm, "mm")),
                   "none of the 9 registration landmarks is on the scan");
  // One landmark 2 cm off: the message names it.
  Points one = person().key;
  one["nose_tip"].z() += 0.02;
  expect_bad_input(fit(sample_files().first, write_landmarks(one, mm, "mm")), "nose_tip");
}

TEST(FitCli, MissingKeyPointsThatCannotBeEstimated) {
  Points missing = person().key;
  missing.erase("nasion");           // a key point with no estimate_from rule
  missing.erase("forehead_center");  // estimated from nasion among others
  const CliResult r =
      fit(sample_files().first, write_landmarks(missing, scanner_frame(0.001), "mm"));
  expect_bad_input(r, "missing key points");
  EXPECT_NE(r.err.find("nasion"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("forehead_center"), std::string::npos) << r.err;
}

TEST(FitCli, DuplicateLandmarks) {
  // The same name twice in the file.
  const Similarity mm = scanner_frame(0.001);
  std::string text = test::slurp(write_landmarks(person().key, mm, "mm"));
  const Json nose = point_json(mm.apply(person().key.at("nose_tip").transpose()).transpose());
  const std::string key = "\"points\": {";
  const size_t at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + key.size(), "\"nose_tip\": " + nose.dump() + ",");
  expect_bad_input(fit(sample_files().first, test::write_text(".json", text)),
                   "\"nose_tip\" appears twice");
  // Two names at one position.
  Points same = person().key;
  same["nose_wing_left"] = same.at("nose_tip");
  expect_bad_input(fit(sample_files().first, write_landmarks(same, mm, "mm")), "same position");
}

TEST(FitCli, HeadThousandTimesTooLargeOrSmallForTheStatedUnits) {
  // Scan and landmarks in metres, the landmark file says millimetres: a 0.2 mm head.
  const Similarity m = scanner_frame(1.0), mm = scanner_frame(0.001);
  const std::string scan_m = write_scan(front_scan(), m);
  expect_bad_input(fit(scan_m, write_landmarks(person().key, m, "mm")), "units");
  // Scan and landmarks in millimetres, the file says metres: a 200 m head.
  expect_bad_input(fit(sample_files().first, write_landmarks(person().key, mm, "m")), "units");
  // Landmarks in millimetres as stated, the scan in metres: after registration the scan
  // is a thousandth of a head.
  expect_bad_input(fit(scan_m, sample_files().second), "scan");
}

TEST(FitCli, ScanWithNothingInFrontOfTheFace) {
  const Similarity mm = scanner_frame(0.001);
  // Only the back of the head.
  const std::string back = write_scan(range_scan(person().surface, 0.0015, false), mm);
  expect_bad_input(fit(back, sample_files().second), "no surface in front of the face");
  // Only the mouth, the chin and the neck: the eye landmarks lie where the scan has nothing.
  Mesh lower = range_scan(person().surface, 0.0015, true, -0.13);
  {
    Mesh cut;
    std::vector<Eigen::RowVector3i> tris;
    for (Eigen::Index f = 0; f < lower.F.rows(); ++f)
      if (lower.V(lower.F(f, 0), 1) < -0.02 && lower.V(lower.F(f, 1), 1) < -0.02 &&
          lower.V(lower.F(f, 2), 1) < -0.02)
        tris.push_back(lower.F.row(f));
    lower.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t k = 0; k < tris.size(); ++k) lower.F.row(static_cast<Eigen::Index>(k)) = tris[k];
  }
  expect_bad_input(fit(write_scan(lower, mm), sample_files().second),
                   "landmark 'eye_outer_corner_left' is");
}

TEST(FitCli, EmptyScan) {
  const std::string header_only =
      test::write_text(".ply",
                       "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float "
                       "y\nproperty float z\n"
                       "element face 0\nproperty list uchar int vertex_indices\nend_header\n");
  expect_bad_input(fit(header_only, sample_files().second), header_only);
  const std::string nothing = test::write_text(".obj", "");
  expect_bad_input(fit(nothing, sample_files().second), nothing);
}

TEST(FitCli, FiveMillionTriangleScan) {
  // The sample scanned at a finer depth-image spacing: about 5M triangles. The slowest case
  // here: about 30 s on a loaded 2-core machine. It is fitted on a copy decimated to about
  // 1M triangles (FitOptions::decimate_above), which keeps the peak under 1 GiB (2.4 GiB
  // before the decimation).
  const Mesh dense = range_scan(person().surface, 0.000114, true);
  ASSERT_GT(dense.F.rows(), 5000000);
  const std::string scan = write_scan(dense, scanner_frame(0.001));
  const std::string report = test::temp_path(".json");
  const CliResult r = fit(scan, sample_files().second, "--report " + report);
  std::printf("  %lld triangles: exit %d in %.1f s, peak memory %.0f MiB\n",
              static_cast<long long>(dense.F.rows()), r.code, r.seconds, r.max_rss_mib);
  std::remove(scan.c_str());
  if (r.code == 2) {
    expect_bad_input(r, "too large");
    return;
  }
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = Json::parse(test::slurp(report));
  EXPECT_TRUE(j["topology_identical"].get<bool>());
  EXPECT_GE(j["scan_decimated"]["from_triangles"].get<long long>(),
            static_cast<long long>(dense.F.rows()));  // plus filled holes
  EXPECT_GT(j["scan_decimated"]["cell"].get<double>(), 0.0);
  EXPECT_NEAR(j["scan_faces"].get<double>(), 1e6, 0.15e6);  // the decimated copy
  EXPECT_NE(r.out.find("scan decimated from"), std::string::npos) << r.out;
  EXPECT_LT(r.max_rss_mib, 1024.0);
  for (const auto& [stage, seconds] : j["seconds"].items())
    std::printf("    %-16s %.2f s\n", stage.c_str(), seconds.get<double>());
}

// Without --landmarks the CLI runs the landmark detector (HEAD_RECON_DETECT names it).
class ScopedDetector {
 public:
  explicit ScopedDetector(const std::string& command) { setenv("HEAD_RECON_DETECT", command.c_str(), 1); }
  ~ScopedDetector() { unsetenv("HEAD_RECON_DETECT"); }
};

TEST(FitCli, NoLandmarksAndNoDetector) {
  ScopedDetector detector("/nonexistent/head-recon-detect");
  const std::string out = test::temp_path(".obj");
  expect_bad_input(run_cli("fit --scan " + sample_files().first + " --out " + out), "cannot run /nonexistent");
  EXPECT_FALSE(std::ifstream(out).good());
}

TEST(FitCli, DetectedLandmarksOnASphereFindNoFace) {
  if (!std::ifstream("/opt/head_recon/mediapipe/bin/python").good()) GTEST_SKIP() << "mediapipe is not installed";
  Mesh sphere = test::make_icosphere(4, 90.0);
  const std::string scan = test::temp_path(".ply");
  save_mesh(scan, sphere);
  const std::string out = test::temp_path(".obj");
  const CliResult r = run_cli("fit --scan " + scan + " --landmarks auto --out " + out);
  expect_bad_input(r, "no face found");
  EXPECT_NE(r.err.find("--landmarks FILE"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(out).good());
}
