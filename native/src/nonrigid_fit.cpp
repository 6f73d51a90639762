#include "head_recon/nonrigid_fit.h"

#include <Eigen/SparseCore>
#include <algorithm>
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
  if (!(o.constraint_stiffness_ratio >= 0))
    throw InvalidInput(kWhere + ": constraint_stiffness_ratio must be >= 0, got " + number(o.constraint_stiffness_ratio));
  if (!(o.constraint_weight >= 0) || !std::isfinite(o.constraint_weight))
    throw InvalidInput(kWhere + ": constraint_weight must be >= 0 and finite, got " + number(o.constraint_weight));
  if (!(o.anchor_weight >= 0) || !std::isfinite(o.anchor_weight))
    throw InvalidInput(kWhere + ": anchor_weight must be >= 0 and finite, got " + number(o.anchor_weight));
  if (!(o.reverse_weight >= 0) || !std::isfinite(o.reverse_weight))
    throw InvalidInput(kWhere + ": reverse_weight must be >= 0 and finite, got " + number(o.reverse_weight));
  if (o.reverse_samples < 1)
    throw InvalidInput(kWhere + ": reverse_samples must be >= 1, got " + std::to_string(o.reverse_samples));
}


void validate_sliding(const std::vector<int>& sliding, Index n_constraints) {
  std::vector<char> seen(static_cast<std::size_t>(n_constraints), 0);
  for (int k : sliding) {
    if (k < 0 || k >= n_constraints)
      throw InvalidInput(kWhere + ": sliding constraint " + std::to_string(k) + " is out of range (" +
                         std::to_string(n_constraints) + " constraints)");
    if (seen[static_cast<std::size_t>(k)]++)
      throw InvalidInput(kWhere + ": sliding constraint " + std::to_string(k) + " is listed twice");
  }
}

enum : unsigned char { kAccepted, kFar, kOnBoundary, kNormal };

/// Which closest-point pairs count: within the round's threshold, not on the scan's
/// boundary, normals within the angle (either sign).
struct PairRules {
  const ScanSurface& scan;
  const ScanBoundary& boundary;
  bool check_angle;
  bool signed_normals;
  double min_cos;

  PairRules(const ScanSurface& s, const ScanBoundary& b, const NonrigidFitOptions& o)
      : scan(s), boundary(b), check_angle(o.signed_normals || o.max_normal_angle_deg < 90.0),
        signed_normals(o.signed_normals), min_cos(std::cos(o.max_normal_angle_deg * M_PI / 180.0)) {}

  /// Verdict of the pair of query i, whose vertex normal is vn (used when check_angle).
  unsigned char judge(const ClosestPoints& cp, Index i, double threshold, const Eigen::RowVector3d& vn) const {
    const int tri = cp.triangles(i);
    if (tri < 0 || !(cp.distances(i) < threshold)) return kFar;
    if (on_scan_boundary(scan, boundary, tri, cp.barycentric.row(i).transpose())) return kOnBoundary;
    if (!check_angle) return kAccepted;
    return agree(triangle_normal(scan.vertices(), scan.triangles(), tri), vn) ? kAccepted : kNormal;
  }

  /// True when the two directions (any length) are within the angle (ignoring their signs
  /// unless signed_normals).
  bool agree(const Eigen::RowVector3d& a, const Eigen::RowVector3d& b) const {
    if (!check_angle) return true;
    const double la = a.norm(), lb = b.norm();
    if (!(la > 0 && lb > 0)) return true;
    const double cos = a.dot(b) / (la * lb);
    return (signed_normals ? cos : std::abs(cos)) >= min_cos;
  }

  static Eigen::RowVector3d triangle_normal(const MatrixXd& V, const Eigen::MatrixXi& T, Index t) {
    const Eigen::RowVector3d a = V.row(T(t, 0)), b = V.row(T(t, 1)), c = V.row(T(t, 2));
    return (b - a).cross(c - a);
  }
};

/// The scan vertices the reverse pairs sample (every k-th, none on the boundary) with their
/// normals.
struct ReverseSamples {
  std::vector<Index> ids;
  MatrixXd points, normals;
};

ReverseSamples reverse_samples(const ScanSurface& scan, const ScanBoundary& boundary, const NonrigidFitOptions& o) {
  ReverseSamples s;
  if (!(o.reverse_weight > 0)) return s;
  const Index n = scan.n_vertices();
  const Index stride = std::max<Index>(1, (n + o.reverse_samples - 1) / o.reverse_samples);
  // Only vertices some triangle uses: a scan's stray vertices carry no surface.
  Eigen::VectorXi used = Eigen::VectorXi::Zero(n);
  for (Index t = 0; t < scan.n_triangles(); ++t)
    for (int k = 0; k < 3; ++k) used(scan.triangles()(t, k)) = 1;
  for (Index v = 0; v < n; v += stride)
    if (used(v) && !boundary.vertices(v)) s.ids.push_back(v);
  const MatrixXd N = vertex_normals(scan.vertices(), scan.triangles());
  s.points.resize(static_cast<Index>(s.ids.size()), 3);
  s.normals.resize(s.points.rows(), 3);
  for (std::size_t i = 0; i < s.ids.size(); ++i) {
    s.points.row(static_cast<Index>(i)) = scan.vertices().row(s.ids[i]);
    s.normals.row(static_cast<Index>(i)) = N.row(s.ids[i]);
  }
  return s;
}

/// Adds the scan -> mesh pairs of one round: each sample's closest point on the mesh at V,
/// kept when within threshold, on a triangle whose weighted corners are all in the region,
/// with agreeing normals; weight w. Returns the pairs kept.
Index add_reverse_pairs(const MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXi& T,
                        const Eigen::VectorXi& region, const PairRules& rules, const ReverseSamples& samples,
                        double threshold, double w, std::vector<Eigen::Triplet<double>>& entries, MatrixXd& rhs) {
  const ScanSurface current(V, F, SurfaceBuild::few_queries);
  const ClosestPoints cp = current.closest_points(samples.points, threshold);
  Index kept = 0;
  for (Index i = 0; i < samples.points.rows(); ++i) {
    const int tri = cp.triangles(i);
    if (tri < 0 || !(cp.distances(i) < threshold)) continue;
    const double b[3] = {1.0 - cp.barycentric(i, 0) - cp.barycentric(i, 1), cp.barycentric(i, 0), cp.barycentric(i, 1)};
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && (b[k] <= 1e-6 || region(T(tri, k)));
    if (!inside || !rules.agree(PairRules::triangle_normal(V, T, tri), samples.normals.row(i))) continue;
    for (int a = 0; a < 3; ++a) {
      rhs.row(T(tri, a)) += w * b[a] * samples.points.row(i);
      for (int c = 0; c < 3; ++c) entries.emplace_back(T(tri, a), T(tri, c), w * b[a] * b[c]);
    }
    ++kept;
  }
  return kept;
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

MatrixXd sliding_targets(const MatrixXd& V, const Eigen::VectorXi& vertices, const MatrixXd& given,
                         const std::vector<int>& chain) {
  MatrixXd targets = given;
  const std::size_t n = chain.size();
  if (n < 2) return targets;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::RowVector3d x = V.row(vertices(chain[i]));
    const Eigen::RowVector3d here = given.row(chain[i]);
    Eigen::RowVector3d best = here;
    double best_d = (x - here).squaredNorm();
    for (int side : {-1, 1}) {
      const std::ptrdiff_t j = static_cast<std::ptrdiff_t>(i) + side;
      if (j < 0 || j >= static_cast<std::ptrdiff_t>(n)) continue;
      const Eigen::RowVector3d mid = 0.5 * (here + given.row(chain[static_cast<std::size_t>(j)]));
      const Eigen::RowVector3d d = mid - here;
      const double len2 = d.squaredNorm();
      if (!(len2 > 0)) continue;
      const double u = std::clamp((x - here).dot(d) / len2, 0.0, 1.0);
      const Eigen::RowVector3d p = here + u * d;
      if ((x - p).squaredNorm() < best_d) best_d = (x - p).squaredNorm(), best = p;
    }
    targets.row(chain[i]) = best;
  }
  return targets;
}

NonrigidFitResult nonrigid_fit(const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
                               const ScanBoundary& boundary, const Eigen::VectorXi& constraint_vertices,
                               const MatrixXd& constraint_targets, const NonrigidFitOptions& options,
                               const std::vector<int>& sliding, const MatrixXd& rest) {
  validate(mesh, region, constraint_vertices, constraint_targets, options);
  if (rest.size() > 0 && (rest.rows() != mesh.V.rows() || rest.cols() != 3 || !rest.allFinite()))
    throw InvalidInput(kWhere + ": rest must be #V by 3 and finite (" + std::to_string(mesh.V.rows()) + " vertices)");
  validate_sliding(sliding, constraint_vertices.size());
  if (boundary.vertices.size() != scan.n_vertices() || boundary.triangles.size() != scan.n_triangles())
    throw InvalidInput(kWhere + ": the boundary is not the scan's (use find_scan_boundary on this scan)");
  const Index n = mesh.V.rows();
  const MatrixXd& X0 = mesh.V;
  const Eigen::SparseMatrix<double> L = uniform_laplacian(face_side_neighbours(mesh.F, n));
  MatrixXd LX0 = L * (rest.size() > 0 ? rest : X0);

  // Constant part of the diagonal and the right-hand side: anchors, constraints, and a tiny
  // pull to the start so a piece with no data or anchor is never singular.
  constexpr double kFloor = 1e-9;
  Eigen::VectorXd fixed_diag = Eigen::VectorXd::Constant(n, kFloor);
  MatrixXd fixed_rhs = kFloor * X0;
  for (Index v = 0; v < n; ++v)
    if (region(v) == 0) {
      fixed_diag(v) += options.anchor_weight;
      fixed_rhs.row(v) += options.anchor_weight * X0.row(v);
    }

  std::vector<Index> region_ids;
  for (Index v = 0; v < n; ++v)
    if (region(v)) region_ids.push_back(v);
  const Index m = static_cast<Index>(region_ids.size());

  const PairRules rules(scan, boundary, options);
  const ReverseSamples samples = reverse_samples(scan, boundary, options);
  const double reverse_weight =
      samples.ids.empty() ? 0.0 : options.reverse_weight * static_cast<double>(m) / static_cast<double>(samples.ids.size());

  // The mesh's triangles, which the reverse pairs' closest points lie on.
  const Eigen::MatrixXi mesh_T = reverse_weight > 0 ? triangulate(mesh.F) : Eigen::MatrixXi(0, 3);

  NonrigidFitResult result;
  result.V = X0;
  result.matched = Eigen::VectorXi::Zero(n);
  // One pattern for every round: the Laplacian's, and with reverse pairs every pair of
  // corners of a triangle (a reverse pair couples them; a quad's diagonal is not a
  // Laplacian entry). L_pattern is L on that pattern (explicit zeros where L has none).
  Eigen::SparseMatrix<double> L_pattern = L;
  if (reverse_weight > 0) {
    std::vector<Eigen::Triplet<double>> corners;
    for (Index t = 0; t < mesh_T.rows(); ++t)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) corners.emplace_back(mesh_T(t, a), mesh_T(t, b), 0.0);
    Eigen::SparseMatrix<double> P(n, n);
    P.setFromTriplets(corners.begin(), corners.end());
    L_pattern = L + P;
  }
  SparseCholesky solver(kWhere);
  solver.analyze_pattern(L_pattern);
  MatrixXd targets;
  const std::size_t steps = options.stiffness.size();
  std::vector<unsigned char> verdict(static_cast<std::size_t>(m));
  for (std::size_t s = 0; s < steps; ++s) {
    const double stiffness = options.stiffness[s];
    if (options.rebase_from_step >= 0 && static_cast<int>(s) >= options.rebase_from_step) LX0 = L * result.V;
    const double t = steps > 1 ? static_cast<double>(s) / static_cast<double>(steps - 1) : 1.0;
    const double threshold =
        options.max_distance_start * std::pow(options.max_distance_end / options.max_distance_start, t);
    const double constraint_weight = std::min(options.constraint_weight, options.constraint_stiffness_ratio * stiffness);
    for (int round = 0; round < options.iterations_per_step; ++round) {
      MatrixXd queries(m, 3);
      for (Index i = 0; i < m; ++i) queries.row(i) = result.V.row(region_ids[static_cast<std::size_t>(i)]);
      const ClosestPoints cp = scan.closest_points(queries, threshold);
      const MatrixXd N = rules.check_angle ? vertex_normals(result.V, mesh.F) : MatrixXd();
      parallel_for(m, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        for (std::ptrdiff_t i = begin; i < end; ++i)
          verdict[static_cast<std::size_t>(i)] =
              rules.judge(cp, i, threshold, rules.check_angle ? N.row(region_ids[static_cast<std::size_t>(i)]) : Eigen::RowVector3d());
      });
      Eigen::VectorXd diag = fixed_diag;
      MatrixXd rhs = fixed_rhs + stiffness * LX0;
      targets = sliding_targets(result.V, constraint_vertices, constraint_targets, sliding);
      for (Index k = 0; k < constraint_vertices.size(); ++k) {
        diag(constraint_vertices(k)) += constraint_weight;
        rhs.row(constraint_vertices(k)) += constraint_weight * targets.row(k);
      }
      result.matched.setZero();
      result.n_matched = result.n_rejected_boundary = result.n_rejected_normal = result.n_rejected_far = 0;
      for (Index i = 0; i < m; ++i) {
        const Index v = region_ids[static_cast<std::size_t>(i)];
        switch (verdict[static_cast<std::size_t>(i)]) {
          case kAccepted:
            diag(v) += 1.0;
            rhs.row(v) += cp.points.row(i);
            result.matched(v) = 1;
            ++result.n_matched;
            break;
          case kFar:
            ++result.n_rejected_far;
            break;
          case kOnBoundary:
            ++result.n_rejected_boundary;
            break;
          default:
            ++result.n_rejected_normal;
            break;
        }
      }
      Eigen::SparseMatrix<double> A = stiffness * L_pattern;
      A.diagonal() += diag;
      if (reverse_weight > 0) {
        std::vector<Eigen::Triplet<double>> entries;
        result.n_reverse_matched =
            add_reverse_pairs(result.V, mesh.F, mesh_T, region, rules, samples, threshold, reverse_weight, entries, rhs);
        Eigen::SparseMatrix<double> R(n, n);
        R.setFromTriplets(entries.begin(), entries.end());
        A += R;  // R lies within the pattern, so A keeps it
      }
      solver.factorize(A);
      result.V = solver.solve(rhs);
      ++result.rounds;
    }
  }
  return result;
}

}  // namespace head_recon
