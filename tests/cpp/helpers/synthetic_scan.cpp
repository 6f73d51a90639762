#include "helpers/synthetic_scan.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace head_recon::test {

const HeadTemplate& generic() {
  static const HeadTemplate t = load_template(HEAD_RECON_SOURCE_DIR "/blend_templates");
  return t;
}

Eigen::MatrixXd another_person(const HeadTemplate& t) {
  Eigen::MatrixXd V = t.mesh.V;
  const Eigen::Vector3d nose = t.points[static_cast<size_t>(t.index_of("nose_tip"))].position;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    Eigen::Vector3d p = V.row(v).transpose();
    const double bump = 0.004 * std::exp(-(p - nose).squaredNorm() / (2 * 0.012 * 0.012));
    p = Eigen::Vector3d(1.05 * p.x(), 0.97 * p.y(), 1.02 * p.z()) +
        Eigen::Vector3d(0, -0.3 * bump, bump);
    V.row(v) = p.transpose();
  }
  return V;
}

Mesh range_scan(const ScanSurface& surface, double step, bool from_front, double y0) {
  const double x0 = -0.085, x1 = 0.085, y1 = 0.11;
  const int nx = static_cast<int>((x1 - x0) / step) + 1,
            ny = static_cast<int>((y1 - y0) / step) + 1;
  const double z = from_front ? 1.0 : -1.0;
  Eigen::MatrixXd origins(static_cast<Eigen::Index>(nx) * ny, 3), dirs(origins.rows(), 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      origins.row(static_cast<Eigen::Index>(j) * nx + i) << x0 + i * step, y0 + j * step, z;
      dirs.row(static_cast<Eigen::Index>(j) * nx + i) << 0, 0, -z;
    }
  const RayHits hits = surface.cast_rays(origins, dirs);
  std::vector<int> id(static_cast<size_t>(origins.rows()), -1);
  Eigen::Index n = 0;
  for (Eigen::Index k = 0; k < origins.rows(); ++k)
    if (hits.hit[k]) id[static_cast<size_t>(k)] = static_cast<int>(n++);
  Mesh scan;
  scan.V.resize(n, 3);
  for (Eigen::Index k = 0; k < origins.rows(); ++k)
    if (hits.hit[k]) scan.V.row(id[static_cast<size_t>(k)]) = hits.points.row(k);
  std::vector<Eigen::RowVector3i> tris;
  tris.reserve(static_cast<size_t>(2 * n));
  auto joined = [&](int a, int b, int c) {
    if (a < 0 || b < 0 || c < 0) return false;
    const double za = scan.V(a, 2), zb = scan.V(b, 2), zc = scan.V(c, 2);
    return std::max({za, zb, zc}) - std::min({za, zb, zc}) < 0.004;
  };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const auto at = [&](int ii, int jj) { return id[static_cast<size_t>(jj) * nx + ii]; };
      const int a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      // Counter-clockwise seen from the scanner.
      if (from_front) {
        if (joined(a, b, c)) tris.push_back({a, b, c});
        if (joined(a, c, d)) tris.push_back({a, c, d});
      } else {
        if (joined(a, c, b)) tris.push_back({a, c, b});
        if (joined(a, d, c)) tris.push_back({a, d, c});
      }
    }
  scan.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t k = 0; k < tris.size(); ++k) scan.F.row(static_cast<Eigen::Index>(k)) = tris[k];
  return scan;
}

}  // namespace head_recon::test
