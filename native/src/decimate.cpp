#include "head_recon/decimate.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"

namespace head_recon {
namespace {

using Index = Eigen::Index;

/// Corner k of triangle j of face f's fan (0, j + 1, j + 2).
inline int fan_corner(const Eigen::MatrixXi& F, Index f, int j, int k) { return F(f, k == 0 ? 0 : j + k); }

/// Per cluster (a piece of the surface in one cell): the area-weighted plane quadric (A: 6 entries of a symmetric 3 by 3, b, c)
/// and the sum and count of its vertices.
struct CellSums {
  std::array<double, 10> q{};  // a00 a01 a02 a11 a12 a22 b0 b1 b2 c
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
};

/// The point of the cell: the quadric's minimum, solved on the eigenvectors whose
/// eigenvalue is not negligible (a flat cell fixes only the normal direction, a crease two;
/// the rest is the vertices' mean), or the mean when that minimum leaves the cell's
/// neighbourhood.
Eigen::Vector3d representative(const CellSums& s, double cell) {
  const Eigen::Vector3d mean = s.sum / s.count;
  Eigen::Matrix3d A;
  A << s.q[0], s.q[1], s.q[2], s.q[1], s.q[3], s.q[4], s.q[2], s.q[4], s.q[5];
  const Eigen::Vector3d b(s.q[6], s.q[7], s.q[8]);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  const double largest = eig.eigenvalues().cwiseAbs().maxCoeff();
  if (!(largest > 0)) return mean;
  const Eigen::Vector3d residual = -b - A * mean;
  Eigen::Vector3d x = mean;
  for (int i = 0; i < 3; ++i) {
    const double lambda = eig.eigenvalues()[i];
    if (lambda > 1e-3 * largest) x += eig.eigenvectors().col(i) * (eig.eigenvectors().col(i).dot(residual) / lambda);
  }
  if (!x.allFinite() || (x - mean).cwiseAbs().maxCoeff() > cell) return mean;
  return x;
}

/// One clustering with cells of edge `cell` from `lo`.
Mesh cluster(const Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& extent, double cell) {
  const Eigen::MatrixXd& V = mesh.V;
  const Eigen::MatrixXi& F = mesh.F;
  std::array<std::uint64_t, 3> dims{};
  for (int d = 0; d < 3; ++d) dims[d] = static_cast<std::uint64_t>(std::floor(extent[d] / cell)) + 1;
  std::vector<std::uint64_t> key(static_cast<std::size_t>(V.rows()));
  for (Index v = 0; v < V.rows(); ++v) {
    std::array<std::uint64_t, 3> c{};
    for (int d = 0; d < 3; ++d)
      c[d] = std::min(dims[d] - 1, static_cast<std::uint64_t>(std::max(0.0, std::floor((V(v, d) - lo[d]) / cell))));
    key[static_cast<std::size_t>(v)] = c[0] + dims[0] * (c[1] + dims[1] * c[2]);
  }
  // A cell's vertices become one vertex per piece of the surface inside the cell (joined
  // by edges within it): two sheets that pass through one cell (closed lips, an eyelid
  // slit, the two sides of an ear's rim) are not merged.
  std::vector<int> parent(key.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&parent](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      if (key[a] != key[b]) continue;
      const int ra = find(a), rb = find(b);
      if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
    }
  }
  std::vector<std::uint64_t>().swap(key);
  std::vector<int> cell_of(parent.size());
  std::vector<int> id_of_root(parent.size(), -1);
  int cells = 0;
  for (std::size_t v = 0; v < parent.size(); ++v) {
    const int r = find(static_cast<int>(v));
    if (id_of_root[r] < 0) id_of_root[r] = cells++;
    cell_of[v] = id_of_root[r];
  }
  std::vector<int>().swap(parent);
  std::vector<int>().swap(id_of_root);

  std::vector<CellSums> sums(static_cast<std::size_t>(cells));
  for (Index v = 0; v < V.rows(); ++v) {
    CellSums& s = sums[static_cast<std::size_t>(cell_of[v])];
    s.sum += V.row(v).transpose();
    ++s.count;
  }
  for (Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int j = 0; j + 2 < n; ++j) {
      const int a = fan_corner(F, f, j, 0), b = fan_corner(F, f, j, 1), c = fan_corner(F, f, j, 2);
      const Eigen::Vector3d pa = V.row(a), pb = V.row(b), pc = V.row(c);
      const Eigen::Vector3d normal = (pb - pa).cross(pc - pa);
      const double twice_area = normal.norm();
      if (!(twice_area > 0)) continue;
      const Eigen::Vector3d u = normal / twice_area;
      const double w = 0.5 * twice_area, e = -u.dot(pa);
      const std::array<double, 10> q = {w * u[0] * u[0], w * u[0] * u[1], w * u[0] * u[2], w * u[1] * u[1],
                                        w * u[1] * u[2], w * u[2] * u[2], w * u[0] * e,    w * u[1] * e,
                                        w * u[2] * e,    w * e * e};
      for (const int corner : {a, b, c}) {
        std::array<double, 10>& to = sums[static_cast<std::size_t>(cell_of[corner])].q;
        for (int i = 0; i < 10; ++i) to[i] += q[i];
      }
    }
  }
  Eigen::MatrixXd points(cells, 3);
  for (int c = 0; c < cells; ++c) points.row(c) = representative(sums[static_cast<std::size_t>(c)], cell).transpose();
  std::vector<CellSums>().swap(sums);
  // Kept triangles: corners in three cells and not turned over by the clustering (a fold
  // would face against its neighbours), written with the smallest cell first (the winding
  // unchanged) and with their corners sorted for finding duplicates.
  std::vector<std::array<int, 6>> kept;
  for (Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int j = 0; j + 2 < n; ++j) {
      const int a = fan_corner(F, f, j, 0), b = fan_corner(F, f, j, 1), c = fan_corner(F, f, j, 2);
      std::array<int, 3> t = {cell_of[a], cell_of[b], cell_of[c]};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      const Eigen::Vector3d pa = V.row(a), pb = V.row(b), pc = V.row(c);
      const Eigen::Vector3d qa = points.row(t[0]), qb = points.row(t[1]), qc = points.row(t[2]);
      if (!((qb - qa).cross(qc - qa).dot((pb - pa).cross(pc - pa)) > 0)) continue;
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      std::array<int, 3> s = t;
      std::sort(s.begin(), s.end());
      kept.push_back({s[0], s[1], s[2], t[0], t[1], t[2]});
    }
  }
  std::vector<int>().swap(cell_of);
  // Duplicates (the same three cells, either winding) are kept once: the first in sorted order.
  std::sort(kept.begin(), kept.end());
  kept.erase(std::unique(kept.begin(), kept.end(),
                         [](const std::array<int, 6>& x, const std::array<int, 6>& y) {
                           return x[0] == y[0] && x[1] == y[1] && x[2] == y[2];
                         }),
             kept.end());

  std::vector<int> new_index(static_cast<std::size_t>(cells), -1);
  int used = 0;
  for (const auto& t : kept)
    for (int k = 3; k < 6; ++k)
      if (new_index[static_cast<std::size_t>(t[k])] < 0) new_index[static_cast<std::size_t>(t[k])] = used++;
  Mesh out;
  out.V.resize(used, 3);
  for (int c = 0; c < cells; ++c)
    if (new_index[static_cast<std::size_t>(c)] >= 0)
      out.V.row(new_index[static_cast<std::size_t>(c)]) = points.row(c);
  out.F.resize(static_cast<Index>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i)
    for (int k = 0; k < 3; ++k) out.F(static_cast<Index>(i), k) = new_index[static_cast<std::size_t>(kept[i][3 + k])];
  return out;
}

}  // namespace

Index triangle_count(const Eigen::MatrixXi& F) {
  Index n = 0;
  for (Index f = 0; f < F.rows(); ++f) n += face_size(F, f) - 2;
  return n;
}

DecimateResult decimate(const Mesh& mesh, Index target_triangles) {
  if (target_triangles < 100)
    throw InvalidInput("decimate: the target must be at least 100 triangles, got " + std::to_string(target_triangles));
  if (mesh.is_point_cloud()) throw InvalidInput("decimate: a point cloud has no triangles to decimate");
  validate_mesh(mesh, "decimate");
  check_extent(mesh, "decimate");
  DecimateResult result;
  result.triangles_before = triangle_count(mesh.F);
  double area = 0;
  for (Index f = 0; f < mesh.F.rows(); ++f) {
    const int n = face_size(mesh.F, f);
    for (int j = 0; j + 2 < n; ++j) {
      const Eigen::Vector3d a = mesh.V.row(fan_corner(mesh.F, f, j, 0)), b = mesh.V.row(fan_corner(mesh.F, f, j, 1)),
                            c = mesh.V.row(fan_corner(mesh.F, f, j, 2));
      area += 0.5 * (b - a).cross(c - a).norm();
    }
  }
  const Eigen::Vector3d lo = mesh.V.colwise().minCoeff().transpose();
  const Eigen::Vector3d extent = mesh.V.colwise().maxCoeff().transpose() - lo;
  // A surface crosses about 1.5 * area / cell^2 cells (the mean of |nx| + |ny| + |nz| over
  // directions), each a vertex with about two triangles; the cell is never so small that
  // the grid's cells outnumber 2^62.
  double cell = std::sqrt(3.0 * area / static_cast<double>(target_triangles));
  cell = std::max(cell, extent.maxCoeff() * 1e-6);
  for (int attempt = 0;; ++attempt) {
    result.mesh = cluster(mesh, lo, extent, cell);
    const double ratio = static_cast<double>(result.mesh.F.rows()) / static_cast<double>(target_triangles);
    if ((ratio >= 0.85 && ratio <= 1.15) || attempt == 3) break;
    cell *= std::sqrt(ratio);
  }
  result.cell = cell;
  return result;
}

}  // namespace head_recon
