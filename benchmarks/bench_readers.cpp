// Benchmark: the project's strict OBJ reader against a maintained peer, tinyobjloader
// (Debian's libtinyobjloader-dev, double precision), in the same run:
// (a) seconds to read a 1M-triangle OBJ (best and median of 5) and the ratio of the bests;
// (b) which of the bad inputs that tests/cpp/io_test.cpp feeds the OBJ reader each one
//     rejects (tinyobjloader "rejects" when LoadObj returns false).
//   bench_readers [triangles]     (default 1000000)
#include <tiny_obj_loader.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "head_recon/mesh.h"

namespace {

// Seconds of each of `runs` calls of f, fastest first.
template <typename F>
std::vector<double> sorted_seconds(int runs, F&& f) {
  std::vector<double> seconds;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
    seconds.push_back(elapsed.count());
  }
  std::sort(seconds.begin(), seconds.end());
  return seconds;
}

/// A wavy n by n height field of about `triangles` triangles, its coordinates rounded to
/// 1e-6 as scanner software exports them ("0.012345").
head_recon::Mesh wavy_sheet(long triangles) {
  const int n = static_cast<int>(std::sqrt(triangles / 2.0)) + 1;
  head_recon::Mesh m;
  m.V.resize(static_cast<Eigen::Index>(n) * n, 3);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = 0.2 * i / (n - 1), y = 0.2 * j / (n - 1);
      const double z = 0.01 * std::sin(97 * x) * std::cos(71 * y);
      m.V.row(static_cast<Eigen::Index>(j) * n + i) << x, y, z;
    }
  }
  m.V = (m.V.array() * 1e6).round() / 1e6;
  m.F.resize(2L * (n - 1) * (n - 1), 3);
  Eigen::Index f = 0;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  }
  return m;
}

struct PeerResult {
  bool ok = false;
  size_t vertices = 0, triangles = 0;
  bool non_finite = false;
  std::string message;  // first line of tinyobjloader's error or warning
};

PeerResult tinyobj_read(const std::string& path) {
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  PeerResult r;
  r.ok = tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, path.c_str());
  r.vertices = attrib.vertices.size() / 3;
  for (const tinyobj::shape_t& s : shapes) r.triangles += s.mesh.num_face_vertices.size();
  for (tinyobj::real_t x : attrib.vertices) r.non_finite = r.non_finite || !std::isfinite(x);
  r.message = !err.empty() ? err : warn;
  r.message = r.message.substr(0, r.message.find('\n'));
  return r;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

struct BadInput {
  const char* what;
  const char* text;
};

// The OBJ bad inputs of tests/cpp/io_test.cpp (with the limits of 32- and 64-bit indices).
const BadInput kBadObj[] = {
    {"NaN coordinate", "v 0 0 0\nv nan 1 0\nv 1 1 0\nf 1 2 3\n"},
    {"coordinate 1e400 (inf)", "v 0 0 0\nv 1e400 1 0\nv 1 1 0\nf 1 2 3\n"},
    {"malformed number", "v 0 0 0\nv 1 0 x3\nv 1 1 0\nf 1 2 3\n"},
    {"malformed index '3a'", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3a\n"},
    {"vertex index past the end", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n"},
    {"vertex index 0", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"},
    {"relative index before the first", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n"},
    {"index 2^31 (beyond int)", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2147483648\n"},
    {"index 2^63 (beyond int64)", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9223372036854775808\n"},
    {"uv index past the end", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n"},
    {"face with 2 corners", "v 0 0 0\nv 1 0 0\nf 1 2\n"},
    {"empty file", ""},
    {"no vertices", "# only a comment\nmtllib x.mtl\n"},
};

}  // namespace

int main(int argc, char** argv) {
  const long triangles = argc > 1 ? std::atol(argv[1]) : 1000000;
  const head_recon::Mesh mesh = wavy_sheet(triangles);
  const std::string path =
      (std::filesystem::temp_directory_path() / "head_recon_bench_readers.obj").string();
  head_recon::save_mesh(path, mesh);
  std::printf("file: %s, %ld vertices, %ld triangles, %.1f MB (OBJ, 6 decimals)\n", path.c_str(),
              static_cast<long>(mesh.V.rows()), static_cast<long>(mesh.F.rows()),
              std::filesystem::file_size(path) / 1e6);

  const int runs = 5;
  const std::vector<double> ours = sorted_seconds(runs, [&] {
    const head_recon::Mesh m = head_recon::load_mesh(path);
    if (m.F.rows() != mesh.F.rows() || m.V != mesh.V) std::exit(1);
  });
  const std::vector<double> peer = sorted_seconds(runs, [&] {
    const PeerResult r = tinyobj_read(path);
    if (!r.ok || r.triangles != static_cast<size_t>(mesh.F.rows())) std::exit(1);
  });
  std::printf("\n%-42s %8s %8s %8s\n", "read the OBJ (5 runs)", "best s", "median s", "vs ours");
  std::printf("%-42s %8.3f %8.3f %8s\n", "head_recon load_mesh (checks + Mesh)", ours.front(),
              ours[runs / 2], "1.00");
  std::printf("%-42s %8.3f %8.3f %8.2f\n", "peer: tinyobjloader LoadObj (double)", peer.front(),
              peer[runs / 2], peer.front() / ours.front());

  std::printf("\n%-34s %-9s %s\n", "bad OBJ input", "ours", "tinyobjloader");
  int peer_rejects = 0, ours_rejects = 0;
  for (const BadInput& c : kBadObj) {
    const std::string file = write_temp("head_recon_bench_readers_bad.obj", c.text);
    bool rejected = false;
    try {
      head_recon::load_mesh(file);
    } catch (const head_recon::InvalidInput&) {
      rejected = true;
    }
    ours_rejects += rejected;
    const PeerResult r = tinyobj_read(file);
    peer_rejects += !r.ok;
    std::string peer = r.ok ? "accepts: " + std::to_string(r.vertices) + " vertices, " +
                                  std::to_string(r.triangles) + " faces" +
                                  (r.non_finite ? ", non-finite coordinates" : "")
                            : "rejects";
    if (!r.message.empty()) peer += " (\"" + r.message.substr(0, 60) + "\")";
    std::printf("%-34s %-9s %s\n", c.what, rejected ? "rejects" : "ACCEPTS", peer.c_str());
    std::filesystem::remove(file);
  }
  const int cases = static_cast<int>(sizeof(kBadObj) / sizeof(kBadObj[0]));
  std::printf("\nrejected: ours %d of %d, tinyobjloader %d of %d\n", ours_rejects, cases,
              peer_rejects, cases);
  std::filesystem::remove(path);
  return 0;
}
