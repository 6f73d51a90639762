#include "head_recon/fine_fit.h"

#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

const std::string kWhere = "fine_fit";
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void validate(const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
              const FineFitOptions& options) {
  validate_mesh(mesh, kWhere);
  if (mesh.F.rows() == 0)
    throw InvalidInput(kWhere + ": the mesh has no faces (vertex normals need faces)");
  if (region.size() != mesh.V.rows())
    throw InvalidInput(kWhere + ": region has " + std::to_string(region.size()) + " entries for " +
                       std::to_string(mesh.V.rows()) + " vertices");
  for (Index v = 0; v < region.size(); ++v)
    if (region(v) != 0 && region(v) != 1)
      throw InvalidInput(kWhere + ": region(" + std::to_string(v) + ") is " +
                         std::to_string(region(v)) + "; use 1 (may move) or 0 (stays)");
  if (!(options.max_distance > 0))
    throw InvalidInput(kWhere + ": max_distance must be > 0, got " + number(options.max_distance));
  if (!options.axis_origin.allFinite())
    throw InvalidInput(kWhere + ": axis_origin holds NaN or Inf");
  if (!(options.max_normal_angle_deg >= 0 && options.max_normal_angle_deg <= 180))
    throw InvalidInput(kWhere + ": max_normal_angle_deg must be in [0, 180], got " +
                       number(options.max_normal_angle_deg));
  if (options.smoothing_iterations < 0)
    throw InvalidInput(kWhere + ": smoothing_iterations must be >= 0, got " +
                       std::to_string(options.smoothing_iterations));
  const Eigen::VectorXi& rejected = options.rejected_triangles;
  if (rejected.size() != 0 && rejected.size() != scan.n_triangles())
    throw InvalidInput(kWhere + ": rejected_triangles has " + std::to_string(rejected.size()) +
                       " entries for " + std::to_string(scan.n_triangles()) + " scan triangles");
  for (Index t = 0; t < rejected.size(); ++t)
    if (rejected(t) != 0 && rejected(t) != 1)
      throw InvalidInput(kWhere + ": rejected_triangles(" + std::to_string(t) + ") is " +
                         std::to_string(rejected(t)) + "; use 0 or 1");
}

enum class Outcome : unsigned char { moved, no_hit, too_far, rejected_normal, rejected_triangle };

// What one direction's first hit offers, from worst to best.
enum class Candidate : unsigned char { none, too_far, rejected_normal, rejected_triangle, accepted };

// Jacobi averaging of the displacements D (#V by 3) over the moved vertices.
void smooth_displacements(const Eigen::MatrixXi& F, const Eigen::VectorXi& moved,
                          const std::vector<Index>& moved_ids, int iterations, MatrixXd& D) {
  const std::vector<std::vector<Index>> neighbours = face_side_neighbours(F, D.rows());
  MatrixXd next = D;
  for (int pass = 0; pass < iterations; ++pass) {
    parallel_for(static_cast<std::ptrdiff_t>(moved_ids.size()),
                 [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                   for (std::ptrdiff_t i = begin; i < end; ++i) {
                     const Index v = moved_ids[static_cast<std::size_t>(i)];
                     Eigen::RowVector3d sum = D.row(v);
                     double count = 1.0;
                     for (const Index u : neighbours[static_cast<std::size_t>(v)]) {
                       if (moved(u) == 0) continue;
                       sum += D.row(u);
                       count += 1.0;
                     }
                     next.row(v) = sum / count;
                   }
                 });
    D.swap(next);  // rows of unmoved vertices are zero in both
  }
}

}  // namespace

FineFitResult fine_fit(const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
                       const FineFitOptions& options) {
  validate(mesh, region, scan, options);
  const Index vertex_count = mesh.V.rows();
  const MatrixXd N = vertex_normals(mesh.V, mesh.F);
  const bool cylindrical = options.mode == ProjectionMode::cylindrical;

  // The projection line of every region vertex that has one.
  std::vector<Index> line_vertex;
  Index region_count = 0;
  for (Index v = 0; v < vertex_count; ++v) {
    if (region(v) == 0) continue;
    ++region_count;
  }
  MatrixXd origins(region_count, 3), directions(region_count, 3);
  Eigen::VectorXd inward_limit(region_count);
  line_vertex.reserve(static_cast<std::size_t>(region_count));
  for (Index v = 0; v < vertex_count; ++v) {
    if (region(v) == 0) continue;
    Eigen::RowVector3d direction;
    double limit = kInf;
    if (cylindrical) {
      direction = mesh.V.row(v) - options.axis_origin.transpose();
      direction.y() = 0.0;
      limit = direction.norm();
      if (!(limit > 1e-12 * (1.0 + mesh.V.row(v).norm()))) continue;
      direction /= limit;
    } else {
      direction = N.row(v);
      if (direction.squaredNorm() == 0.0) continue;
    }
    const Index l = static_cast<Index>(line_vertex.size());
    origins.row(l) = mesh.V.row(v);
    directions.row(l) = direction;
    inward_limit(l) = limit;
    line_vertex.push_back(v);
  }
  const Index line_count = static_cast<Index>(line_vertex.size());
  origins.conservativeResize(line_count, 3);
  directions.conservativeResize(line_count, 3);

  RayHits forward, backward;
  if (line_count > 0) {
    forward = scan.cast_rays(origins, directions);
    backward = scan.cast_rays(origins, -directions);
  }

  const bool check_angle = options.signed_normals || options.max_normal_angle_deg < 90.0;
  const double min_cos = std::cos(options.max_normal_angle_deg * M_PI / 180.0);
  const Eigen::VectorXi& rejected = options.rejected_triangles;
  std::vector<Outcome> outcome(static_cast<std::size_t>(line_count), Outcome::no_hit);
  MatrixXd target(line_count, 3);
  parallel_for(line_count, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t l = begin; l < end; ++l) {
      const Index v = line_vertex[static_cast<std::size_t>(l)];
      const Eigen::Vector3d normal = N.row(v).transpose();
      auto judge = [&](const RayHits& hits, double limit) {
        if (!hits.hit[l] || hits.distances(l) > limit) return Candidate::none;
        if (!(hits.distances(l) < options.max_distance)) return Candidate::too_far;
        if (check_angle && normal.squaredNorm() > 0.0) {
          const double cos = normal.dot(hits.normals.row(l).transpose());
          if ((options.signed_normals ? cos : std::abs(cos)) < min_cos) return Candidate::rejected_normal;
        }
        if (rejected.size() != 0 && rejected(hits.triangles(l)) != 0) return Candidate::rejected_triangle;
        return Candidate::accepted;
      };
      const Candidate out = judge(forward, kInf);
      const Candidate in = judge(backward, inward_limit(l));
      const bool use_out =
          out == Candidate::accepted &&
          (in != Candidate::accepted || forward.distances(l) <= backward.distances(l));
      if (use_out || in == Candidate::accepted) {
        outcome[static_cast<std::size_t>(l)] = Outcome::moved;
        target.row(l) = use_out ? forward.points.row(l) : backward.points.row(l);
      } else if (out == Candidate::rejected_triangle || in == Candidate::rejected_triangle) {
        outcome[static_cast<std::size_t>(l)] = Outcome::rejected_triangle;
      } else if (out == Candidate::rejected_normal || in == Candidate::rejected_normal) {
        outcome[static_cast<std::size_t>(l)] = Outcome::rejected_normal;
      } else if (out == Candidate::too_far || in == Candidate::too_far) {
        outcome[static_cast<std::size_t>(l)] = Outcome::too_far;
      }
    }
  });

  FineFitResult result;
  result.V = mesh.V;
  result.moved.setZero(vertex_count);
  result.distance.setZero(vertex_count);
  std::vector<Index> moved_ids;
  for (Index l = 0; l < line_count; ++l) {
    const Index v = line_vertex[static_cast<std::size_t>(l)];
    switch (outcome[static_cast<std::size_t>(l)]) {
      case Outcome::moved:
        result.V.row(v) = target.row(l);
        result.moved(v) = 1;
        moved_ids.push_back(v);
        break;
      case Outcome::no_hit:
        ++result.n_no_hit;
        break;
      case Outcome::too_far:
        ++result.n_too_far;
        break;
      case Outcome::rejected_normal:
        ++result.n_rejected_normal;
        break;
      case Outcome::rejected_triangle:
        ++result.n_rejected_triangle;
        break;
    }
  }
  result.n_moved = static_cast<Index>(moved_ids.size());
  result.n_no_hit += region_count - line_count;

  if (options.smoothing_iterations > 0 && !moved_ids.empty()) {
    MatrixXd D = result.V - mesh.V;
    smooth_displacements(mesh.F, result.moved, moved_ids, options.smoothing_iterations, D);
    for (const Index v : moved_ids) result.V.row(v) = mesh.V.row(v) + D.row(v);
  }
  for (const Index v : moved_ids) result.distance(v) = (result.V.row(v) - mesh.V.row(v)).norm();
  return result;
}

}  // namespace head_recon
