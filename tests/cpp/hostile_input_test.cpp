// Hostile and mistaken input: counts no file can hold, unknown statements, trailing data,
// coordinates that overflow distances, raw bytes in messages, degenerate surfaces, and
// outputs that must survive a failed write. Each case once hung, lost data silently or
// exited 0 with a wrong result.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/io.h"
#include "head_recon/landmarks.h"
#include "helpers/cli.h"
#include "helpers/meshes.h"
#include "helpers/synthetic_scan.h"

using namespace head_recon;
namespace fs = std::filesystem;

namespace {

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

std::string load_error(const std::string& suffix, const std::string& content) {
  const std::string path = test::write_text(suffix, content);
  try {
    load_mesh(path);
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(path, 0), 0u) << message;
    return message;
  }
  ADD_FAILURE() << "no InvalidInput for " << suffix << ": " << content.substr(0, 200);
  return "";
}

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InvalidInput";
  return "";
}

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

/// Runs a shell command line (the CLI under a time limit, a file size limit, ...): its exit
/// status, stderr in `err`.
int shell(const std::string& command, std::string* err = nullptr) {
  const std::string err_path = test::temp_path(".err");
  const int status = std::system((command + " 2> " + err_path).c_str());
  if (err) *err = test::slurp(err_path);
  std::remove(err_path.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kCli = HEAD_RECON_CLI;
const std::string kXyz = "property float x\nproperty float y\nproperty float z\n";

std::string binary_triangle_ply(int declared_faces, int faces) {
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + kXyz +
                    "element face " + std::to_string(declared_faces) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put(ply, v);
  for (int f = 0; f < faces; ++f) {
    put(ply, std::uint8_t{3});
    for (std::int32_t i : {0, 1, 2}) put(ply, i);
  }
  return ply;
}

}  // namespace

// --- PLY counts, trailing data, contradictions ----------------------------------------------

TEST(HostilePly, AnElementCountNoFileCanHoldIsRejectedAtOnce) {
  // An element of 2^63 - 1 entries without properties once looped forever (binary and
  // ASCII, in info, distance, fit and load_mesh); the CLI runs under a time limit.
  for (const std::string format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string body = format == "ascii" ? "0 0 0\n1 0 0\n0 1 0\n" : std::string(36, '\0');
    for (const std::string junk : {"element junk 9223372036854775807\n",
                                   "element junk 9223372036854775807\nproperty uchar a\n"}) {
      const std::string path =
          test::write_text(".ply", "ply\nformat " + format + " 1.0\nelement vertex 3\n" + kXyz +
                                       junk + "end_header\n" + body);
      std::string err;
      const int code = shell("timeout 20 " + kCli + " info " + path + " > /dev/null", &err);
      EXPECT_EQ(code, 2) << format << ": " << err;
      EXPECT_CONTAINS(err, path);
      EXPECT_CONTAINS(err, "9223372036854775807 'junk' elements");
      EXPECT_EQ(test::count_lines(err), 1) << err;
    }
  }
}

TEST(HostilePly, PropertylessElementsAndCountsBeyondTheDataAreErrors) {
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + kXyz +
                                         "element junk 2\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
                  "2 'junk' elements with no properties");
  // An empty element of no entries is harmless.
  const Mesh ok = load_mesh(test::write_text(
      ".ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + kXyz +
                  "element junk 0\nend_header\n0 0 0\n1 0 0\n0 1 0\n"));
  EXPECT_EQ(ok.V.rows(), 3);
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\nelement vertex 1000000\n" + kXyz +
                                         "end_header\n0 0 0\n1 0 0\n0 1 0\n"),
                  "file ends before the 1000000 vertices the header declares");
}

TEST(HostilePly, DataAfterTheLastElementIsAnError) {
  // A binary header that declares fewer faces than the file holds once dropped the rest.
  EXPECT_EQ(load_mesh(test::write_text(".ply", binary_triangle_ply(2, 2))).F.rows(), 2);
  EXPECT_CONTAINS(load_error(".ply", binary_triangle_ply(1, 2)),
                  "13 bytes follow the last element");
  // `element face 0` with faces after it: the faces are not silently dropped.
  EXPECT_CONTAINS(load_error(".ply", binary_triangle_ply(0, 1)), "13 bytes follow the last element");
  // `element face 0` and nothing after it is a point cloud (MeshLab writes clouds so).
  EXPECT_TRUE(load_mesh(test::write_text(".ply", binary_triangle_ply(0, 0))).is_point_cloud());
  const std::string ascii = "ply\nformat ascii 1.0\nelement vertex 3\n" + kXyz +
                            "element face 1\nproperty list uchar int vertex_indices\n"
                            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(load_mesh(test::write_text(".ply", ascii + "\n\n")).F.rows(), 1);
  EXPECT_CONTAINS(load_error(".ply", ascii + "3 0 2 1\n"), "line 14: '3' follows the last element");
}

TEST(HostilePly, ContradictoryHeadersAreErrors) {
  const std::string vertex = "element vertex 3\n" + kXyz;
  const std::string body = "end_header\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\nformat binary_little_endian 1.0\n" +
                                         vertex + body),
                  "line 3: a second format line");
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 2.0\n" + vertex + body),
                  "unsupported PLY version");
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\n" + vertex + vertex + body),
                  "a second 'vertex' element");
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\n" + vertex + "property float x\n" +
                                         body),
                  "element 'vertex' has two properties named 'x'");
  const std::string face = "element face 0\nproperty list uchar int vertex_indices\n";
  EXPECT_CONTAINS(load_error(".ply", "ply\nformat ascii 1.0\n" + vertex + face + face + body),
                  "a second 'face' element");
}

// --- OBJ statements ------------------------------------------------------------------------

TEST(HostileObj, AByteOrderMarkIsSkipped) {
  // The BOM once made the first `v` unknown and skipped, shifting every face index.
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n";
  const Mesh plain = load_mesh(test::write_text(".obj", obj));
  const Mesh bom = load_mesh(test::write_text(".obj", "\xEF\xBB\xBF" + obj));
  EXPECT_EQ(bom.V, plain.V);
  EXPECT_EQ(bom.F, plain.F);
  EXPECT_EQ(load_mesh(test::write_text(".off", "\xEF\xBB\xBFOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"))
                .F.rows(),
            1);
  EXPECT_EQ(load_mesh(test::write_text(".xyz", "\xEF\xBB\xBF" "0 0 0\n1 0 0\n")).V.rows(), 2);
}

TEST(HostileObj, UnknownStatementsAreErrorsWithTheirLine) {
  const std::string vs = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  EXPECT_CONTAINS(load_error(".obj", vs + "V 9 9 9\nf 1 2 3\n"), "line 4: unknown statement 'V'");
  EXPECT_CONTAINS(load_error(".obj", vs + "vertex 9 9 9\n"), "line 4: unknown statement 'vertex'");
  EXPECT_CONTAINS(load_error(".obj", vs + "cstype bspline\nsurf 0 1 0 1 1 2 3\n"),
                  "line 4: free-form geometry ('cstype') is not supported");
  // Statements that carry nothing a mesh holds are skipped.
  const Mesh m = load_mesh(test::write_text(
      ".obj", "# comment\nmtllib a.mtl\no head\ng face\ns 1\nusemtl skin\n" + vs +
                  "vn 0 0 1\nvt 0 0\nvp 0.5\nl 1 2\np 3\nf 1 2 3\ns off\n"));
  EXPECT_EQ(m.V.rows(), 3);
  EXPECT_EQ(m.F.rows(), 1);
}

TEST(HostileInput, MessagesNeverEchoRawBytes) {
  const std::string message = load_error(".obj", "v 0 0 0\n\x01\xff\x1b[31m 1 2 3\n");
  EXPECT_CONTAINS(message, "'\\x01\\xff\\x1b[31m'");
  for (const char c : message) {
    const auto u = static_cast<unsigned char>(c);
    EXPECT_TRUE(u >= 0x20 && u < 0x7f) << "raw byte " << static_cast<int>(u) << " in " << message;
  }
}

TEST(HostileInput, ATemplatesMeshNameIsNotEchoedRaw) {
  // The mesh's name comes from the template file: a control byte in it once reached the
  // message raw through the mesh reader's "cannot open" (found by fuzz_template).
  std::ifstream in(std::string(HEAD_RECON_SOURCE_DIR) + "/blend_templates/generic_head.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["mesh"] = "generic\x7f\x1b[31mhead.obj";
  const std::string path = test::write_text(".json", j.dump());
  const std::string message = error_of([&] { load_template(path); });
  EXPECT_EQ(message.rfind(path + ": field 'mesh': ", 0), 0u) << message;
  EXPECT_CONTAINS(message, "generic\\x7f\\x1b[31mhead.obj");
  EXPECT_CONTAINS(message, "cannot open");
  for (const char c : message) {
    const auto u = static_cast<unsigned char>(c);
    EXPECT_TRUE(u >= 0x20 && u < 0x7f) << "raw byte " << static_cast<int>(u) << " in " << message;
  }
}

// --- coordinates and degenerate surfaces ------------------------------------------------------

TEST(HostileInput, CoordinatesThatOverflowDistancesAreRejected) {
  // 1e308 once gave inf distances and sizes with exit 0.
  EXPECT_CONTAINS(load_error(".obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n"),
                  "vertex 1 has the coordinate 1e+308, beyond +-1e+15");
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
                    "property double y\nproperty double z\nend_header\n";
  for (double v : {0.0, 0.0, 0.0, 0.0, -3e16, 0.0}) put(ply, v);
  EXPECT_CONTAINS(load_error(".ply", ply), "vertex 1 has the coordinate -3e+16");
  Mesh m = test::make_tetrahedron();
  m.V(2, 1) = 2e15;
  EXPECT_CONTAINS(error_of([&] { validate_mesh(m, "mesh"); }), "beyond");
  m.V(2, 1) = 1e14;  // large but measurable
  EXPECT_NO_THROW(validate_mesh(m, "mesh"));
}

TEST(HostileInput, SurfacesWithoutAreaAreRejectedUpFront) {
  // Every triangle at one point once took 118 s in `distance`.
  std::string one_point;
  for (int v = 0; v < 3000; ++v) one_point += "v 0.5 0.5 0.5\n";
  for (int f = 0; f < 1000; ++f) {
    one_point += "f " + std::to_string(3 * f + 1) + " " + std::to_string(3 * f + 2) + " " +
                 std::to_string(3 * f + 3) + "\n";
  }
  const std::string point_path = test::write_text(".obj", one_point);
  const std::string good = test::temp_path(".obj");
  save_mesh(good, test::make_icosphere(2));
  const test::CliResult r = test::run_cli("distance " + good + " " + point_path);
  test::expect_bad_input(r, point_path);
  EXPECT_CONTAINS(r.err, "zero extent");
  EXPECT_LT(r.seconds, 10);
  const std::string line_path =
      test::write_text(".obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n");
  const test::CliResult l = test::run_cli("distance " + good + " " + line_path);
  test::expect_bad_input(l, line_path);
  EXPECT_CONTAINS(l.err, "zero area");
  EXPECT_CONTAINS(error_of([&] {
                    const Mesh scan = load_mesh(line_path);
                    ScanSurface surface(scan.V, scan.F);
                  }),
                  "every one of the 2 faces has zero area");
}

// --- landmark files and layouts ---------------------------------------------------------------

TEST(HostileLandmarks, AFolderIsReportedAsAFolder) {
  const std::string dir = test::temp_path("_dir");
  for (const std::string ext : {".json", ".ljson", ".npy", ".csv", ".txt"}) {
    fs::create_directories(dir + ext);
    const std::string message = error_of([&] { load_landmarks(dir + ext, test::generic()); });
    EXPECT_CONTAINS(message, dir + ext);
    EXPECT_CONTAINS(message, "it is a directory");
  }
}

namespace {

// The template's key points (and the iBUG points it names) in millimetres, turned and moved.
Landmarks template_landmarks(const HeadTemplate& t, bool all_points = false) {
  Landmarks l;
  l.units = "mm";
  l.source = "given.json";
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  for (const FeaturePoint& p : t.points) {
    if (p.key || (all_points && p.ibug68 >= 0))
      l.points[p.name] = 1000 * R * p.position + Eigen::Vector3d(10, -20, 300);
  }
  return l;
}

}  // namespace

TEST(HostileLandmarks, TheTemplatesOwnLayoutAndPlacementNoisePass) {
  const HeadTemplate& t = test::generic();
  EXPECT_NO_THROW(check_landmark_layout(template_landmarks(t), t));
  Landmarks noisy = template_landmarks(t, true);
  std::srand(7);
  for (auto& [name, p] : noisy.points) {
    for (int k = 0; k < 3; ++k) p[k] += 3.0 * (std::rand() / double(RAND_MAX) - 0.5);  // +-1.5 mm
  }
  EXPECT_NO_THROW(check_landmark_layout(noisy, t));
}

TEST(HostileLandmarks, MirroredLandmarksAreRefused) {
  // A mirrored iBUG-68 file (left and right swapped) once fitted with RMS 19 mm and 1,182
  // self-intersections, exit 0.
  const HeadTemplate& t = test::generic();
  for (bool all : {false, true}) {
    Landmarks mirrored = template_landmarks(t, all);
    for (auto& [name, p] : mirrored.points) p.x() = -p.x();
    const std::string message = error_of([&] { check_landmark_layout(mirrored, t); });
    EXPECT_CONTAINS(message, "given.json: the landmarks are mirrored");
  }
}

TEST(HostileLandmarks, NearCoincidentLandmarksAreRefused) {
  const HeadTemplate& t = test::generic();
  Landmarks l = template_landmarks(t);
  l.points["nasion"] = l.points["nose_tip"] + Eigen::Vector3d(0.001, 0, 0);  // 1 um
  const std::string message = error_of([&] { check_landmark_layout(l, t); });
  EXPECT_CONTAINS(message, "given.json: landmarks");
  EXPECT_CONTAINS(message, "\"nasion\"");
  EXPECT_CONTAINS(message, "misplaced or duplicated");
}

TEST(HostileLandmarks, AClosedMouthAndShutEyesPass) {
  // iBUG-68 files of closed mouths give 61/67, 62/66, 63/65 one point; shut eyes the lids';
  // many give a mouth corner's outer and inner point (48/60, 54/64) one point.
  const HeadTemplate& t = test::generic();
  Landmarks l = template_landmarks(t, true);
  for (const auto& [a, b] : std::vector<std::pair<int, int>>{
           {61, 67}, {62, 66}, {63, 65}, {48, 60}, {54, 64}, {37, 41}, {38, 40}, {43, 47}, {44, 46}}) {
    const Eigen::Vector3d mid = 0.5 * (l.points[t.ibug68.at(a)] + l.points[t.ibug68.at(b)]);
    l.points[t.ibug68.at(a)] = l.points[t.ibug68.at(b)] = mid;
  }
  EXPECT_NO_THROW(check_landmark_layout(l, t));
  // Written as an iBUG-68 list, the file loads (it was refused as "at the same position").
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 68; ++i) {
    const Eigen::Vector3d p = l.points.at(t.ibug68.at(i));
    rows.push_back({p.x(), p.y(), p.z()});
  }
  const std::string path = test::write_text(".json", rows.dump());
  EXPECT_NO_THROW(check_landmark_layout(load_landmarks(path, t), t));
  // Other pairs at one point are still refused.
  rows[30] = rows[27];
  EXPECT_CONTAINS(error_of([&] { load_landmarks(test::write_text(".json", rows.dump()), t); }),
                  "at the same position");
}

TEST(HostileLandmarks, AScrambledOrderIsRefused) {
  const HeadTemplate& t = test::generic();
  Landmarks l = template_landmarks(t, true);
  Landmarks scrambled = l;
  // Every iBUG row moved 7 places on: the names are the wrong points.
  for (int i = 0; i < 68; ++i) scrambled.points[t.ibug68.at(i)] = l.points.at(t.ibug68.at((i + 7) % 68));
  const std::string message = error_of([&] { check_landmark_layout(scrambled, t); });
  EXPECT_CONTAINS(message, "given.json: ");
}

// --- writes that fail -------------------------------------------------------------------------

TEST(HostileOutput, AFolderOrAMissingFolderIsNotWritten) {
  const Mesh m = test::make_tetrahedron();
  const std::string dir = test::temp_path("_out.obj");
  fs::create_directories(dir);
  EXPECT_CONTAINS(error_of([&] { save_mesh(dir, m); }), "the path is a folder");
  EXPECT_TRUE(fs::is_directory(dir));
  EXPECT_CONTAINS(error_of([&] { write_file_atomically(test::temp_path("_none") + "/r.json", "{}"); }),
                  "does not exist");
  EXPECT_CONTAINS(error_of([&] { write_file_atomically("/dev/null", "{}"); }),
                  "not a regular file");
}

TEST(HostileOutput, AWriteReplacesTheFileWholeAndKeepsItsPermissions) {
  const std::string path = test::temp_path(".json");
  write_file_atomically(path, "old");
  ::chmod(path.c_str(), 0640);
  write_file_atomically(path, "new content");
  EXPECT_EQ(test::slurp(path), "new content");
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  // No temporary file is left beside it.
  for (const auto& entry : fs::directory_iterator(fs::path(path).parent_path())) {
    EXPECT_EQ(entry.path().filename().string().find("." + fs::path(path).filename().string() + ".tmp"),
              std::string::npos);
  }
}

TEST(HostileOutput, AFailedWriteKeepsThePreviousFileAndExitsTwo) {
  // The file size limit (RLIMIT_FSIZE, SIGXFSZ ignored) makes write() fail with EFBIG, as a
  // full disk makes it fail with ENOSPC: a report once became a 0-byte file with exit 0.
  const std::string dir = test::temp_path("_fsize");
  fs::create_directories(dir);
  const std::string in = dir + "/in.obj", out = dir + "/out.obj", report = dir + "/r.json";
  save_mesh(in, test::make_icosphere(3));
  write_file_atomically(out, "previous good file\n");
  write_file_atomically(report, "previous report\n");
  std::string err;
  const int code = shell("sh -c \"trap '' XFSZ; ulimit -f 8; exec " + kCli + " subdivide " + in +
                             " " + out + " --levels 2\" > /dev/null",
                         &err);
  EXPECT_EQ(code, 2) << err;
  EXPECT_EQ(test::count_lines(err), 1) << err;
  EXPECT_CONTAINS(err, out);
  EXPECT_CONTAINS(err, "File too large");
  EXPECT_EQ(test::slurp(out), "previous good file\n");
  int entries = 0;
  for (const auto& entry : fs::directory_iterator(dir)) entries += entry.is_regular_file();
  EXPECT_EQ(entries, 3) << "a temporary file was left behind";
}

TEST(HostileOutput, AReadOnlyOrFullFileSystemKeepsThePreviousFile) {
  // A real small tmpfs, mounted in a private mount namespace (needs root and unshare; CI runs
  // as root).
  if (::geteuid() != 0 || shell("unshare -m true") != 0) GTEST_SKIP() << "needs root and unshare";
  const std::string dir = test::temp_path("_tmpfs");
  fs::create_directories(dir);
  const std::string in = test::temp_path(".obj");
  save_mesh(in, test::make_icosphere(4));
  std::string err;
  // Full: 64 KiB cannot hold the subdivided sphere; the previous file survives.
  int code = shell("unshare -m sh -c 'mount -t tmpfs -o size=64k tmpfs " + dir + " && echo old > " +
                       dir + "/out.obj && " + kCli + " subdivide " + in + " " + dir +
                       "/out.obj --levels 2 > /dev/null; c=$?; cat " + dir +
                       "/out.obj >&2; ls -a " + dir + " | wc -l >&2; exit $c'",
                   &err);
  EXPECT_EQ(code, 2) << err;
  EXPECT_CONTAINS(err, "No space left on device");
  EXPECT_CONTAINS(err, "\nold\n3\n");  // old content; only ., .. and out.obj
  // Read-only: the write is refused and says why.
  code = shell("unshare -m sh -c 'mount -t tmpfs tmpfs " + dir + " && echo old > " + dir +
                   "/out.obj && mount -o remount,ro " + dir + " && " + kCli + " subdivide " + in +
                   " " + dir + "/out.obj > /dev/null; c=$?; cat " + dir + "/out.obj >&2; exit $c'",
               &err);
  EXPECT_EQ(code, 2) << err;
  EXPECT_CONTAINS(err, "Read-only file system");
  EXPECT_CONTAINS(err, "\nold\n");
}

namespace {

// Starts the CLI with `args` (stdout and stderr discarded) and returns its process id.
pid_t start_cli(const std::string& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string cmd = "exec " + kCli + " " + args + " > /dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

}  // namespace

TEST(HostileOutput, AKilledOrConcurrentWriteLeavesTheOldFileOrACompleteNewOne) {
  // Outputs were written in place: a SIGKILL during the write (3 of 3 trials) or two fits
  // on one path left a corrupt file.
  const std::string dir = test::temp_path("_kill");
  fs::create_directories(dir);
  const std::string in = dir + "/in.obj", out = dir + "/out.ply";
  save_mesh(in, test::make_icosphere(4));
  const Mesh old_mesh = test::make_tetrahedron();
  save_mesh(out, old_mesh);
  const std::string probe = dir + "/probe.ply";
  const test::CliResult run = test::run_cli("subdivide " + in + " " + probe + " --levels 2");
  EXPECT_EQ(run.code, 0);
  const Eigen::Index new_vertices = load_mesh(probe).V.rows();
  int old_kept = 0, new_complete = 0;
  const auto old_size = fs::file_size(out);
  for (int trial = 0; trial < 6; ++trial) {
    // Killed the moment the write starts: when out.ply or a new file in the folder changes.
    const pid_t pid = start_cli("subdivide " + in + " " + out + " --levels 2");
    const auto files = [&] { return std::distance(fs::directory_iterator(dir), fs::directory_iterator()); };
    const auto before = files();
    int status = 0;
    bool exited = false;
    for (int poll = 0; poll < 200000 && !exited; ++poll) {
      std::error_code ec;
      if (fs::file_size(out, ec) != old_size || files() != before) break;
      exited = ::waitpid(pid, &status, WNOHANG) == pid;
      ::usleep(50);
    }
    if (!exited) {
      ::usleep(static_cast<useconds_t>(1000 * trial));  // 0 .. 5 ms into the write
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
    }
    const Eigen::Index n = load_mesh(out).V.rows();  // throws for a partial file
    EXPECT_TRUE(n == old_mesh.V.rows() || n == new_vertices) << n;
    (n == new_vertices ? new_complete : old_kept) += 1;
    save_mesh(out, old_mesh);
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().filename().string()[0] == '.') fs::remove(entry.path());
    }
  }
  // Two writers on one path: both finish, the file is one of their complete results.
  const pid_t a = start_cli("subdivide " + in + " " + out + " --levels 2");
  const pid_t b = start_cli("subdivide " + in + " " + out + " --levels 1");
  int status_a = 0, status_b = 0;
  ::waitpid(a, &status_a, 0);
  ::waitpid(b, &status_b, 0);
  EXPECT_EQ(WEXITSTATUS(status_a), 0);
  EXPECT_EQ(WEXITSTATUS(status_b), 0);
  const Eigen::Index n = load_mesh(out).V.rows();
  EXPECT_TRUE(n == new_vertices || n < new_vertices / 3) << n;
  int entries = 0;
  for (const auto& entry : fs::directory_iterator(dir)) entries += entry.is_regular_file();
  EXPECT_EQ(entries, 3);  // in.obj, out.ply, probe.ply
  std::cout << "killed writes: " << old_kept << " kept the old file, " << new_complete
            << " left the complete new one\n";
}
