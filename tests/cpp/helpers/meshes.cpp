#include "helpers/meshes.h"

#include <atomic>
#include <cstdint>
#include <mutex>
#include <random>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <unistd.h>
#include <utility>
#include <vector>

namespace head_recon::test {

Mesh make_tetrahedron() {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  return m;
}

Mesh make_cube_quads() {
  Mesh m;
  m.V.resize(8, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1;
  m.F.resize(6, 4);
  m.F << 0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4, 1, 2, 6, 5, 2, 3, 7, 6, 3, 0, 4, 7;
  return m;
}

Mesh make_icosphere(int levels, double radius) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], a, c});
      next.push_back({tri[1], b, a});
      next.push_back({tri[2], c, b});
      next.push_back({a, b, c});
    }
    f.swap(next);
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = radius * v[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i].transpose();
  return m;
}

Mesh make_grid(int nx, int ny, bool quads) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  m.UV.resize((nx + 1) * (ny + 1), 2);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const int id = j * (nx + 1) + i;
      m.V.row(id) << double(i) / nx, double(j) / ny, 0.0;
      m.UV.row(id) << double(i) / nx, double(j) / ny;
    }
  m.F.resize(quads ? nx * ny : 2 * nx * ny, quads ? 4 : 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
      if (quads) {
        m.F.row(f++) << a, b, c, d;
      } else {
        m.F.row(f++) << a, b, c;
        m.F.row(f++) << a, c, d;
      }
    }
  m.FUV = m.F;
  return m;
}

Mesh make_ellipsoid(int nu, int nv, double a, double b, double c) {
  Mesh m;
  const int rings = nv - 1;  // rings of vertices between the poles
  m.V.resize(nu * rings + 2, 3);
  for (int j = 0; j < rings; ++j) {
    const double theta = M_PI * (j + 1) / nv;
    for (int i = 0; i < nu; ++i) {
      const double phi = 2 * M_PI * i / nu;
      m.V.row(j * nu + i) << a * std::sin(theta) * std::cos(phi), b * std::cos(theta),
          c * std::sin(theta) * std::sin(phi);
    }
  }
  const int top = nu * rings, bottom = top + 1;
  m.V.row(top) << 0, b, 0;
  m.V.row(bottom) << 0, -b, 0;
  std::vector<Eigen::Vector3i> f;
  for (int i = 0; i < nu; ++i) {
    const int i1 = (i + 1) % nu;
    f.push_back({top, i1, i});
    for (int j = 0; j + 1 < rings; ++j) {
      const int p = j * nu + i, q = j * nu + i1, r = (j + 1) * nu + i1, s = (j + 1) * nu + i;
      f.push_back({p, q, r});
      f.push_back({p, r, s});
    }
    f.push_back({bottom, (rings - 1) * nu + i, (rings - 1) * nu + i1});
  }
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t k = 0; k < f.size(); ++k) m.F.row(static_cast<Eigen::Index>(k)) = f[k].transpose();
  return m;
}

std::string temp_path(const std::string& suffix) {
  // The process id and a counter are unique only among live processes: an earlier run's
  // file with a reused id would be taken for this test's output. A random token, and a
  // name no file has yet, make the path new.
  static std::atomic<int> counter{0};
  static std::mt19937_64 random{std::random_device{}()};
  static std::mutex lock;
  const auto dir = std::filesystem::temp_directory_path() / "head_recon_tests";
  std::filesystem::create_directories(dir);
  for (;;) {
    std::uint64_t token;
    {
      const std::lock_guard<std::mutex> guard(lock);
      token = random();
    }
    const auto path = dir / ("t" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" +
                             std::to_string(token % 1000000007ULL) + suffix);
    if (!std::filesystem::exists(path)) return path.string();
  }
}

std::string write_text(const std::string& suffix, const std::string& text) {
  const std::string path = temp_path(suffix);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace head_recon::test
