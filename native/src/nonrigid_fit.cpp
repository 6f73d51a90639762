#include "head_recon/nonrigid_fit.h"

#include <Eigen/SparseCore>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/laplacian.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

const std::string kWhere = "nonrigid_fit";

std::string number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void validate(const Mesh& mesh, const Eigen::VectorXi& region, const Eigen::VectorXi& constraint_vertices,
              const MatrixXd& constraint_targets, const NonrigidFitOptions& o) {
  validate_mesh(mesh, kWhere);
  if (mesh.F.rows() == 0) throw InvalidInput(kWhere + ": the mesh has no faces");
  if (region.size() != mesh.V.rows())
    throw InvalidInput(kWhere + ": region has " + std::to_string(region.size()) + " entries for " +
                       std::to_string(mesh.V.rows()) + " vertices");
  for (Index v = 0; v < region.size(); ++v)
    if (region(v) != 0 && region(v) != 1)
      throw InvalidInput(kWhere + ": region(" + std::to_string(v) + ") is " + std::to_string(region(v)) +
                         "; use 1 (matched to the scan) or 0 (follows)");
  if (constraint_targets.rows() != constraint_vertices.size() ||
      (constraint_targets.rows() > 0 && constraint_targets.cols() != 3))
    throw InvalidInput(kWhere + ": constraint_targets must be #K by 3 for #K = " +
                       std::to_string(constraint_vertices.size()) + " constraint vertices");
  if (!constraint_targets.allFinite()) throw InvalidInput(kWhere + ": constraint_targets hold NaN or Inf");
  for (Index k = 0; k < constraint_vertices.size(); ++k)
    if (constraint_vertices(k) < 0 || constraint_vertices(k) >= mesh.V.rows())
      throw InvalidInput(kWhere + ": constraint vertex " + std::to_string(constraint_vertices(k)) +
                         " is out of range");
  if (o.stiffness.empty()) throw InvalidInput(kWhere + ": the stiffness schedule is empty");
  for (double s : o.stiffness)
    if (!(s > 0) || !std::isfinite(s))
      throw InvalidInput(kWhere + ": stiffness weights must be positive and finite, got " + number(s));
  if (o.iterations_per_step < 1)
    throw InvalidInput(kWhere + ": iterations_per_step must be >= 1, got " + std::to_string(o.iterations_per_step));
  if (!(o.max_distance_end > 0) || !(o.max_distance_start >= o.max_distance_end) || !std::isfinite(o.max_distance_start))
    throw InvalidInput(kWhere + ": need 0 < max_distance_end <= max_distance_start (finite), got " +
                       number(o.max_distance_start) + " and " + number(o.max_distance_end));
  if (!(o.max_normal_angle_deg >= 0 && o.max_normal_angle_deg <= 180))
    throw InvalidInput(kWhere + ": max_normal_angle_deg must be in [0, 180], got " + number(o.max_normal_angle_deg));
  if (!(o.constraint_weight >= 0) || !std::isfinite(o.constraint_weight))
    throw InvalidInput(kWhere + ": constraint_weight must be >= 0 and finite, got " + number(o.constraint_weight));
  if (!(o.anchor_weight >= 0) || !std::isfinite(o.anchor_weight))
    throw InvalidInput(kWhere + ": anchor_weight must be >= 0 and finite, got " + number(o.anchor_weight));
}

}  // namespace

ScanBoundary find_scan_boundary(const ScanSurface& scan) {
  const Eigen::MatrixXi& T = scan.triangles();
  const EdgeTopology topology = edge_topology(T, scan.n_vertices());
  ScanBoundary boundary;
  boundary.vertices = Eigen::VectorXi::Zero(scan.n_vertices());
  boundary.triangles = Eigen::VectorXi::Zero(T.rows());
  for (const int e : boundary_edges(topology)) {
    boundary.vertices(topology.ends(e, 0)) = 1;
    boundary.vertices(topology.ends(e, 1)) = 1;
    ++boundary.edges;
  }
  for (Index t = 0; t < T.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      if (boundary.vertices(T(t, k))) boundary.triangles(t) = 1;
  return boundary;
}

bool on_scan_boundary(const ScanSurface& scan, const ScanBoundary& boundary, int triangle,
                      const Eigen::Vector2d& barycentric) {
  if (triangle < 0 || triangle >= scan.n_triangles() || !boundary.triangles(triangle)) return false;
  const double w[3] = {1.0 - barycentric.x() - barycentric.y(), barycentric.x(), barycentric.y()};
  for (int k = 0; k < 3; ++k)
    if (w[k] > 1e-6 && !boundary.vertices(scan.triangles()(triangle, k))) return false;
  return true;
}

NonrigidFitResult nonrigid_fit(const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
                               const ScanBoundary& boundary, const Eigen::VectorXi& constraint_vertices,
                               const MatrixXd& constraint_targets, const NonrigidFitOptions& options) {
  validate(mesh, region, constraint_vertices, constraint_targets, options);
  if (boundary.vertices.size() != scan.n_vertices() || boundary.triangles.size() != scan.n_triangles())
    throw InvalidInput(kWhere + ": the boundary is not the scan's (use find_scan_boundary on this scan)");
  const Index n = mesh.V.rows();
  const MatrixXd& X0 = mesh.V;
  const Eigen::SparseMatrix<double> L = uniform_laplacian(face_side_neighbours(mesh.F, n));
  const MatrixXd LX0 = L * X0;

  // Constant part of the diagonal and the right-hand side: constraints and anchors, plus a
  // tiny pull to the start so a piece with no data or anchor is never singular.
  constexpr double kFloor = 1e-9;
  Eigen::VectorXd fixed_diag = Eigen::VectorXd::Constant(n, kFloor);
  MatrixXd fixed_rhs = kFloor * X0;
  for (Index v = 0; v < n; ++v)
    if (region(v) == 0) {
      fixed_diag(v) += options.anchor_weight;
      fixed_rhs.row(v) += options.anchor_weight * X0.row(v);
    }
  for (Index k = 0; k < constraint_vertices.size(); ++k) {
    fixed_diag(constraint_vertices(k)) += options.constraint_weight;
    fixed_rhs.row(constraint_vertices(k)) += options.constraint_weight * constraint_targets.row(k);
  }

  std::vector<Index> region_ids;
  for (Index v = 0; v < n; ++v)
    if (region(v)) region_ids.push_back(v);
  const Index m = static_cast<Index>(region_ids.size());

  const bool check_angle = options.max_normal_angle_deg < 90.0;
  const double min_abs_cos = std::cos(options.max_normal_angle_deg * M_PI / 180.0);
  const Eigen::MatrixXi& T = scan.triangles();
  const MatrixXd& SV = scan.vertices();

  NonrigidFitResult result;
  result.V = X0;
  result.matched = Eigen::VectorXi::Zero(n);
  SparseCholesky solver(kWhere);
  solver.analyze_pattern(L);
  Eigen::SparseMatrix<double> A;
  const std::size_t steps = options.stiffness.size();
  enum : unsigned char { accepted, far, boundary_point, normal };
  std::vector<unsigned char> verdict(static_cast<std::size_t>(m));
  for (std::size_t s = 0; s < steps; ++s) {
    const double stiffness = options.stiffness[s];
    const double t = steps > 1 ? static_cast<double>(s) / static_cast<double>(steps - 1) : 1.0;
    const double threshold =
        options.max_distance_start * std::pow(options.max_distance_end / options.max_distance_start, t);
    for (int round = 0; round < options.iterations_per_step; ++round) {
      MatrixXd queries(m, 3);
      for (Index i = 0; i < m; ++i) queries.row(i) = result.V.row(region_ids[static_cast<std::size_t>(i)]);
      const ClosestPoints cp = scan.closest_points(queries, threshold);
      const MatrixXd N = check_angle ? vertex_normals(result.V, mesh.F) : MatrixXd();
      parallel_for(m, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        for (std::ptrdiff_t i = begin; i < end; ++i) {
          const int tri = cp.triangles(i);
          unsigned char& out = verdict[static_cast<std::size_t>(i)];
          if (tri < 0 || !(cp.distances(i) < threshold)) {
            out = far;
          } else if (on_scan_boundary(scan, boundary, tri, cp.barycentric.row(i).transpose())) {
            out = boundary_point;
          } else if (check_angle) {
            const Eigen::Vector3d a = SV.row(T(tri, 0)), b = SV.row(T(tri, 1)), c = SV.row(T(tri, 2));
            const Eigen::Vector3d fn = (b - a).cross(c - a);
            const Eigen::Vector3d vn = N.row(region_ids[static_cast<std::size_t>(i)]).transpose();
            const double len = fn.norm();
            out = (len > 0 && vn.squaredNorm() > 0 && std::abs(vn.dot(fn)) < min_abs_cos * len) ? normal : accepted;
          } else {
            out = accepted;
          }
        }
      });
      Eigen::VectorXd diag = fixed_diag;
      MatrixXd rhs = fixed_rhs + stiffness * LX0;
      result.matched.setZero();
      result.n_matched = result.n_rejected_boundary = result.n_rejected_normal = result.n_rejected_far = 0;
      for (Index i = 0; i < m; ++i) {
        const Index v = region_ids[static_cast<std::size_t>(i)];
        switch (verdict[static_cast<std::size_t>(i)]) {
          case accepted:
            diag(v) += 1.0;
            rhs.row(v) += cp.points.row(i);
            result.matched(v) = 1;
            ++result.n_matched;
            break;
          case far:
            ++result.n_rejected_far;
            break;
          case boundary_point:
            ++result.n_rejected_boundary;
            break;
          default:
            ++result.n_rejected_normal;
            break;
        }
      }
      A = stiffness * L;
      A.diagonal() += diag;
      solver.factorize(A);
      result.V = solver.solve(rhs);
      ++result.rounds;
    }
  }
  return result;
}

}  // namespace head_recon
