#include "head_recon/lip_contours.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace head_recon {
namespace {

/// Cylindrical coordinates (thesis eq. 3.4) of one vertex.
Eigen::Vector2d cylindrical(const Eigen::MatrixXd& V, Eigen::Index v) {
  return {std::atan2(V(v, 0), V(v, 2)), V(v, 1)};
}

/// True when p lies inside (or on) the 2D triangle abc, by barycentric coordinates (eq. 3.5).
bool inside(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
            const Eigen::Vector2d& c) {
  const Eigen::Vector2d ab = b - a, ac = c - a, ap = p - a;
  const double d00 = ac.dot(ac), d01 = ac.dot(ab), d11 = ab.dot(ab);
  const double denom = d00 * d11 - d01 * d01;
  if (std::abs(denom) < 1e-300) return false;
  const double d20 = ac.dot(ap), d21 = ab.dot(ap);
  const double alpha = (d11 * d20 - d01 * d21) / denom;  // weight of c
  const double beta = (d00 * d21 - d01 * d20) / denom;   // weight of b
  const double tol = 1e-12;
  return alpha >= -tol && beta >= -tol && alpha + beta <= 1 + tol;
}

}  // namespace

LipContours find_lip_contours(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                              const LipContourOptions& options) {
  Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  validate_mesh(mesh, "lip contours");
  if (F.rows() == 0) throw InvalidInput("lip contours: the mesh has no faces");
  if (!(options.u_min < options.u_max) || !(options.v_min < options.v_max))
    throw InvalidInput("lip contours: the search window is empty (u_min < u_max and v_min < v_max needed)");
  if (!(options.probe_fraction > 0) || options.probe_fraction >= 0.5)
    throw InvalidInput("lip contours: probe_fraction must be in (0, 0.5)");

  // Faces around each vertex: whole faces, not triangles, so a quad counts as the same
  // region whichever diagonal would split it (mirror-symmetric meshes stay symmetric).
  const Eigen::Index n = V.rows();
  std::vector<std::vector<int>> around(static_cast<size_t>(n));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k) around[static_cast<size_t>(F(f, k))].push_back(static_cast<int>(f));
  auto face_contains = [&](Eigen::Index f, const Eigen::Vector2d& p) {
    const Eigen::Vector2d a = cylindrical(V, F(f, 0)), b = cylindrical(V, F(f, 1)), c = cylindrical(V, F(f, 2));
    if (inside(p, a, b, c)) return true;
    if (face_size(F, f) == 3) return false;
    // Both diagonals: a quad folded in projection is then tested the same way whichever
    // corner it starts at.
    const Eigen::Vector2d d = cylindrical(V, F(f, 3));
    return inside(p, a, c, d) || inside(p, a, b, d) || inside(p, b, c, d);
  };

  std::vector<int> window;
  std::vector<double> edge_lengths;
  for (Eigen::Index v = 0; v < n; ++v) {
    const Eigen::Vector2d uv = cylindrical(V, v);
    if (V(v, 2) <= 0 && std::abs(V(v, 0)) < 1e-300) continue;  // on the axis: no direction
    if (uv.x() < options.u_min || uv.x() > options.u_max || uv.y() < options.v_min || uv.y() > options.v_max)
      continue;
    if (around[static_cast<size_t>(v)].empty()) continue;
    window.push_back(static_cast<int>(v));
    for (int f : around[static_cast<size_t>(v)])
      for (int k = 0; k < face_size(F, f); ++k)
        if (F(f, k) != v) edge_lengths.push_back((V.row(F(f, k)) - V.row(v)).norm());
  }
  if (window.empty()) throw InvalidInput("lip contours: no vertex lies in the search window");
  std::nth_element(edge_lengths.begin(), edge_lengths.begin() + edge_lengths.size() / 2, edge_lengths.end());
  const double median_edge = edge_lengths[edge_lengths.size() / 2];

  std::vector<int> upper, lower;
  for (int v : window) {
    const Eigen::Vector2d x = cylindrical(V, v);
    // The probe offset in v: a fraction of an edge, so it stays inside the vertex's own
    // triangles where the surface continues.
    const double eps = options.probe_fraction * median_edge;
    const Eigen::Vector2d below(x.x(), x.y() - eps), above(x.x(), x.y() + eps);
    bool has_below = false, has_above = false;
    for (int f : around[static_cast<size_t>(v)]) {
      has_below = has_below || face_contains(f, below);
      has_above = has_above || face_contains(f, above);
    }
    if (has_above && !has_below) upper.push_back(v);
    if (has_below && !has_above) lower.push_back(v);
  }

  if (options.require_visible && (!upper.empty() || !lower.empty())) {
    const ScanSurface surface(V, F);
    auto visible = [&](const std::vector<int>& ids) {
      Eigen::MatrixXd origins(static_cast<Eigen::Index>(ids.size()), 3), dirs(origins.rows(), 3);
      for (size_t i = 0; i < ids.size(); ++i) {
        const Eigen::Index r = static_cast<Eigen::Index>(i);
        const Eigen::Vector3d p = V.row(ids[i]);
        Eigen::Vector3d d(p.x(), 0.0, p.z());
        d.normalize();
        dirs.row(r) = d.transpose();
        origins.row(r) = (p + 1e-3 * median_edge * d).transpose();
      }
      const RayHits hits = surface.cast_rays(origins, dirs);
      std::vector<int> kept;
      for (size_t i = 0; i < ids.size(); ++i)
        if (!hits.hit[static_cast<Eigen::Index>(i)]) kept.push_back(ids[i]);
      return kept;
    };
    upper = visible(upper);
    lower = visible(lower);
  }

  auto sorted_by_x = [&](std::vector<int> ids, const char* which) {
    if (ids.size() < 2)
      throw InvalidInput(std::string("lip contours: found ") + std::to_string(ids.size()) + " vertices on the " +
                         which +
                         " lip's edge; the base mesh needs a parted mouth (separate upper and lower lip) "
                         "inside the search window");
    std::stable_sort(ids.begin(), ids.end(), [&](int a, int b) { return V(a, 0) < V(b, 0); });
    return Eigen::Map<Eigen::VectorXi>(ids.data(), static_cast<Eigen::Index>(ids.size())).eval();
  };
  LipContours result;
  result.upper = sorted_by_x(upper, "upper");
  result.lower = sorted_by_x(lower, "lower");
  return result;
}

}  // namespace head_recon
