#include "head_recon/rbf.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/parallel.h"

namespace head_recon {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

// Relative thresholds of the centre checks (see RbfDeformer::fit).
constexpr double kDuplicateTolerance = 1e-9;  // times the bounding box diagonal
constexpr double kFlatTolerance = 1e-9;       // smallest / largest singular value
constexpr double kResidualTolerance = 1e-8;   // times the largest displacement
constexpr Index kEvaluationBlock = 256;       // points per kernel block in evaluate

// The index a caller knows centre i by: its row in the caller's matrix.
std::string centre_name(const std::vector<Index>* ids, Index i) {
  return std::to_string(ids ? (*ids)[static_cast<std::size_t>(i)] : i);
}

void require_rows_of_3(const MatrixXd& m, const std::string& where, const std::string& what) {
  if (m.cols() != 3)
    throw InvalidInput(where + ": " + what + " must be #n by 3 (got " + std::to_string(m.rows()) +
                       " by " + std::to_string(m.cols()) + ")");
}

void require_finite(const MatrixXd& m, const std::string& where, const std::string& what,
                    const std::vector<Index>* ids = nullptr) {
  for (Index i = 0; i < m.rows(); ++i)
    if (!m.row(i).allFinite())
      throw InvalidInput(where + ": " + what + " " + centre_name(ids, i) +
                         " holds NaN or Inf; give finite coordinates");
}

// All input checks of RbfDeformer::fit; `ids` maps rows to the caller's indices.
void validate_centres(const MatrixXd& centres, const MatrixXd& displacements,
                      const RbfOptions& options, const std::string& where,
                      const std::vector<Index>* ids) {
  if (!(std::isfinite(options.k2) && options.k2 >= 1.0))
    throw InvalidInput(where + ": kernel shift k2 must be finite and >= 1 (got " +
                       std::to_string(options.k2) + ")");
  if (!(std::isfinite(options.regularization) && options.regularization >= 0.0))
    throw InvalidInput(where + ": regularization must be finite and >= 0 (got " +
                       std::to_string(options.regularization) + ")");
  require_rows_of_3(centres, where, "centres");
  require_rows_of_3(displacements, where, "displacements");
  if (centres.rows() != displacements.rows())
    throw InvalidInput(where + ": " + std::to_string(centres.rows()) + " centres but " +
                       std::to_string(displacements.rows()) +
                       " displacements; give one displacement per centre");
  const Index count = centres.rows();
  if (count < 4)
    throw InvalidInput(where + ": needs at least 4 centres for the linear polynomial (got " +
                       std::to_string(count) + ")");
  require_finite(centres, where, "centre", ids);
  require_finite(displacements, where, "displacement of centre", ids);

  // Duplicates: sweep the centres sorted by x, comparing only those within the tolerance.
  const double extent = (centres.colwise().maxCoeff() - centres.colwise().minCoeff()).norm();
  const double tolerance = kDuplicateTolerance * extent;
  std::vector<Index> order(static_cast<std::size_t>(count));
  std::iota(order.begin(), order.end(), Index{0});
  std::sort(order.begin(), order.end(),
            [&](Index a, Index b) { return centres(a, 0) < centres(b, 0); });
  for (std::size_t a = 0; a < order.size(); ++a)
    for (std::size_t b = a + 1; b < order.size(); ++b) {
      const Index i = order[a], j = order[b];
      if (centres(j, 0) - centres(i, 0) > tolerance) break;
      if ((centres.row(i) - centres.row(j)).norm() <= tolerance)
        throw InvalidInput(where + ": centres " + centre_name(ids, std::min(i, j)) + " and " +
                           centre_name(ids, std::max(i, j)) +
                           " coincide (the system would be singular); remove one of them");
    }

  // [1 x y z] has rank 4 exactly when the centred centres span 3 dimensions.
  const MatrixXd centred = centres.rowwise() - centres.colwise().mean();
  const Eigen::Vector3d singular = Eigen::JacobiSVD<MatrixXd>(centred).singularValues();
  if (singular(1) <= kFlatTolerance * singular(0))
    throw InvalidInput(where +
                       ": centres are collinear, so the linear polynomial is undetermined; "
                       "add points off the line and off any plane through it");
  if (singular(2) <= kFlatTolerance * singular(0))
    throw InvalidInput(where +
                       ": centres are coplanar, so the linear polynomial is undetermined; "
                       "add a point off the plane");
}

// g(r) = sqrt(log(r^2 + k^2)) of the distances from p to every centre, written to `out`
// (#M). The centres come as three rows (x, y and z of each centre) so the loop runs over
// contiguous coefficients and vectorises; log1p(s) with s = r^2 + k^2 - 1 is taken as
// log(u) * s / (u - 1), u = 1 + s (exact where u rounds to 1), which keeps the kernel
// accurate near r = 0 when k^2 = 1 while using the vectorised log.
void kernel_row(const Eigen::RowVector3d& p, const Eigen::Matrix<double, 3, Eigen::Dynamic>& centres_xyz,
                double k2, Eigen::Ref<Eigen::ArrayXd> out) {
  const Eigen::ArrayXd s = (centres_xyz.row(0).array() - p.x()).square().transpose() +
                           (centres_xyz.row(1).array() - p.y()).square().transpose() +
                           (centres_xyz.row(2).array() - p.z()).square().transpose() + (k2 - 1.0);
  const Eigen::ArrayXd u = 1.0 + s;
  out = u.log();  // vectorised; Eigen's select is not, so it runs on its own
  out = (u == 1.0).select(s, out * s / (u - 1.0));
  out = out.sqrt();
}

}  // namespace

void RbfDeformer::fit(const MatrixXd& centres, const MatrixXd& displacements,
                      const RbfOptions& options) {
  const std::string where = "RbfDeformer::fit";
  validate_centres(centres, displacements, options, where, nullptr);

  const Index count = centres.rows();
  const Eigen::RowVector3d centroid = centres.colwise().mean();
  const MatrixXd centred = centres.rowwise() - centroid;
  const double scale = std::sqrt(centred.rowwise().squaredNorm().mean());
  const MatrixXd normalised = centred / scale;

  // G = [K + regularization I, P; P^T, 0] with K_ij = g(|c_i - c_j|), P = [1 x y z].
  const Index size = count + 4;
  MatrixXd system = MatrixXd::Zero(size, size);
  Eigen::Matrix<double, 3, Eigen::Dynamic> normalised_xyz = normalised.transpose();
  parallel_for(
      count,
      [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        Eigen::ArrayXd row(count);
        for (Index i = begin; i < end; ++i) {
          kernel_row(normalised.row(i), normalised_xyz, options.k2, row);
          system.block(i, 0, 1, count) = row.transpose().matrix();
          system(i, i) += options.regularization;
          system(i, count) = 1.0;
          system.block<1, 3>(i, count + 1) = normalised.row(i);
        }
      },
      64);
  system.block(count, 0, 4, count) = system.block(0, count, count, 4).transpose();

  MatrixXd rhs = MatrixXd::Zero(size, 3);
  rhs.topRows(count) = displacements;

  const Eigen::PartialPivLU<MatrixXd> lu(system);
  const MatrixXd weights = lu.solve(rhs);
  const double residual = (system * weights - rhs).cwiseAbs().maxCoeff();
  const double tolerance = kResidualTolerance * displacements.cwiseAbs().maxCoeff();
  if (!weights.allFinite() || !(residual <= tolerance)) {
    std::ostringstream message;
    message << where << ": the RBF system is numerically singular (largest residual " << residual
            << ", allowed " << tolerance
            << "); the centres may be nearly coplanar or nearly coincident, or k2 too large "
               "(a flat kernel)";
    throw SolverError(message.str());
  }

  centres_ = centres;
  normalised_centres_ = std::move(normalised_xyz);
  centroid_ = centroid;
  scale_ = scale;
  options_ = options;
  kernel_weights_ = weights.topRows(count);
  polynomial_weights_ = weights.bottomRows(4);
}

MatrixXd RbfDeformer::evaluate(const MatrixXd& points) const {
  const std::string where = "RbfDeformer::evaluate";
  if (!fitted()) throw InvalidInput(where + ": the deformer is not fitted; call fit first");
  require_rows_of_3(points, where, "points");
  require_finite(points, where, "point");

  const Index count = normalised_centres_.cols();
  MatrixXd result(points.rows(), 3);
  parallel_for(
      points.rows(),
      [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        // Block rows by #M + 4, one point per column: kernel values, then 1 x y z.
        MatrixXd basis;
        for (Index first = begin; first < end; first += kEvaluationBlock) {
          const Index rows = std::min<Index>(kEvaluationBlock, end - first);
          basis.resize(count + 4, rows);
          for (Index r = 0; r < rows; ++r) {
            const Eigen::RowVector3d p = (points.row(first + r) - centroid_) / scale_;
            kernel_row(p, normalised_centres_, options_.k2, basis.col(r).head(count).array());
            basis(count, r) = 1.0;
            basis.block<3, 1>(count + 1, r) = p.transpose();
          }
          result.middleRows(first, rows).noalias() =
              basis.topRows(count).transpose() * kernel_weights_ +
              basis.bottomRows(4).transpose() * polynomial_weights_;
        }
      },
      64);
  return result;
}

int opposite_region(int label) {
  switch (label) {
    case kLowerLip: return kUpperLip;
    case kUpperLip: return kLowerLip;
    case kLowerLid: return kUpperLid;
    case kUpperLid: return kLowerLid;
    default: return -1;
  }
}

MatrixXd deform_by_regions(const MatrixXd& vertices, const Eigen::VectorXi& vertex_region,
                           const MatrixXd& centres, const MatrixXd& displacements,
                           const Eigen::VectorXi& centre_region, const RbfOptions& options) {
  const std::string where = "deform_by_regions";
  require_rows_of_3(vertices, where, "vertices");
  require_finite(vertices, where, "vertex");
  if (vertex_region.size() != vertices.rows())
    throw InvalidInput(where + ": vertex_region has " + std::to_string(vertex_region.size()) +
                       " labels for " + std::to_string(vertices.rows()) + " vertices");
  if (centre_region.size() != centres.rows())
    throw InvalidInput(where + ": centre_region has " + std::to_string(centre_region.size()) +
                       " labels for " + std::to_string(centres.rows()) + " centres");
  const auto check_labels = [&](const Eigen::VectorXi& labels, const std::string& what) {
    for (Index i = 0; i < labels.size(); ++i)
      if (labels(i) < kLowerLip || labels(i) > kUpperLid)
        throw InvalidInput(where + ": " + what + " " + std::to_string(i) + " has region " +
                           std::to_string(labels(i)) +
                           "; use 0 (lower lip), 1 (upper lip), 2 (elsewhere), 3 (lower lid) "
                           "or 4 (upper lid)");
  };
  check_labels(vertex_region, "vertex");
  check_labels(centre_region, "centre");
  require_rows_of_3(centres, where, "centres");
  require_rows_of_3(displacements, where, "displacements");
  if (displacements.rows() != centres.rows())
    throw InvalidInput(where + ": " + std::to_string(centres.rows()) + " centres but " +
                       std::to_string(displacements.rows()) +
                       " displacements; give one displacement per centre");

  static const char* const field_names[5] = {"lower-lip field (all centres but the upper lip's)",
                                             "upper-lip field (all centres but the lower lip's)",
                                             "field of all centres",
                                             "lower-lid field (all centres but the upper lid's)",
                                             "upper-lid field (all centres but the lower lid's)"};

  MatrixXd deformed = vertices;
  std::vector<std::vector<Index>> fitted_ids;  // centre subsets already fitted ...
  std::vector<RbfDeformer> fitted_fields;      // ... and their fields
  fitted_ids.reserve(5);
  fitted_fields.reserve(5);
  for (int label = kLowerLip; label <= kUpperLid; ++label) {
    std::vector<Index> targets;
    for (Index v = 0; v < vertex_region.size(); ++v)
      if (vertex_region(v) == label) targets.push_back(v);
    if (targets.empty()) continue;

    // A lip's (lid's) field ignores the other lip's (lid's) centres; the field elsewhere
    // uses them all.
    const int excluded = opposite_region(label);
    std::vector<Index> ids;
    for (Index c = 0; c < centre_region.size(); ++c)
      if (centre_region(c) != excluded) ids.push_back(c);

    const auto known = std::find(fitted_ids.begin(), fitted_ids.end(), ids);
    const RbfDeformer* field = nullptr;
    if (known != fitted_ids.end()) {
      field = &fitted_fields[static_cast<std::size_t>(known - fitted_ids.begin())];
    } else {
      MatrixXd sub_centres(static_cast<Index>(ids.size()), 3);
      MatrixXd sub_displacements(static_cast<Index>(ids.size()), 3);
      for (std::size_t k = 0; k < ids.size(); ++k) {
        sub_centres.row(static_cast<Index>(k)) = centres.row(ids[k]);
        sub_displacements.row(static_cast<Index>(k)) = displacements.row(ids[k]);
      }
      const std::string field_where = where + ", " + field_names[label];
      validate_centres(sub_centres, sub_displacements, options, field_where, &ids);
      RbfDeformer deformer;
      try {
        deformer.fit(sub_centres, sub_displacements, options);
      } catch (const SolverError& error) {
        throw SolverError(field_where + ": " + error.what());
      }
      fitted_ids.push_back(ids);
      fitted_fields.push_back(std::move(deformer));
      field = &fitted_fields.back();
    }

    MatrixXd points(static_cast<Index>(targets.size()), 3);
    for (std::size_t k = 0; k < targets.size(); ++k)
      points.row(static_cast<Index>(k)) = vertices.row(targets[k]);
    const MatrixXd moved = points + field->evaluate(points);
    for (std::size_t k = 0; k < targets.size(); ++k)
      deformed.row(targets[k]) = moved.row(static_cast<Index>(k));
  }
  return deformed;
}

namespace {

// Wraps an angle difference into (-pi, pi].
double wrap_angle(double angle) {
  while (angle > M_PI) angle -= 2.0 * M_PI;
  while (angle <= -M_PI) angle += 2.0 * M_PI;
  return angle;
}

// A polygon in cylindrical (u, v) with u unwrapped along the polygon, so that it may cross
// u = +-pi; points are brought within pi of its mean u before the crossing test.
struct CylindricalPolygon {
  std::vector<Eigen::Vector2d> corners;
  double mean_u = 0.0;
};

CylindricalPolygon to_cylindrical(const MatrixXd& polygon, const std::string& what) {
  const std::string where = "regions_from_polygons";
  require_rows_of_3(polygon, where, what);
  if (polygon.rows() < 3)
    throw InvalidInput(where + ": " + what + " has " + std::to_string(polygon.rows()) +
                       " points; a polygon needs at least 3");
  require_finite(polygon, where, what + " point");
  CylindricalPolygon result;
  double previous_raw = 0.0, u = 0.0, winding = 0.0;
  for (Index k = 0; k < polygon.rows(); ++k) {
    const double raw = std::atan2(polygon(k, 0), polygon(k, 2));
    u = k == 0 ? raw : u + wrap_angle(raw - previous_raw);
    if (k > 0) winding += wrap_angle(raw - previous_raw);
    previous_raw = raw;
    result.corners.emplace_back(u, polygon(k, 1));
    result.mean_u += u;
  }
  winding += wrap_angle(std::atan2(polygon(0, 0), polygon(0, 2)) - previous_raw);
  if (std::abs(winding) > M_PI)
    throw InvalidInput(where + ": " + what +
                       " winds around the vertical (y) axis; a lip polygon must enclose a "
                       "region of the face, not the head");
  result.mean_u /= static_cast<double>(polygon.rows());
  return result;
}

// Crossing rule: a ray from (u, v) towards increasing u crosses the boundary an odd number
// of times exactly when the point is inside.
bool inside(const CylindricalPolygon& polygon, double u, double v) {
  u += 2.0 * M_PI * std::round((polygon.mean_u - u) / (2.0 * M_PI));
  bool in = false;
  const std::size_t n = polygon.corners.size();
  for (std::size_t a = 0, b = n - 1; a < n; b = a++) {
    const Eigen::Vector2d& p = polygon.corners[a];
    const Eigen::Vector2d& q = polygon.corners[b];
    if ((p.y() > v) != (q.y() > v)) {
      const double crossing = p.x() + (v - p.y()) * (q.x() - p.x()) / (q.y() - p.y());
      if (u < crossing) in = !in;
    }
  }
  return in;
}

}  // namespace

Eigen::VectorXi regions_from_polygons(const MatrixXd& points, const MatrixXd& lower_polygon,
                                      const MatrixXd& upper_polygon) {
  const std::string where = "regions_from_polygons";
  require_rows_of_3(points, where, "points");
  require_finite(points, where, "point");
  const CylindricalPolygon lower = to_cylindrical(lower_polygon, "lower_polygon");
  const CylindricalPolygon upper = to_cylindrical(upper_polygon, "upper_polygon");

  Eigen::VectorXi labels(points.rows());
  parallel_for(points.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (Index i = begin; i < end; ++i) {
      const double u = std::atan2(points(i, 0), points(i, 2));
      const double v = points(i, 1);
      labels(i) = inside(lower, u, v) ? kLowerLip : inside(upper, u, v) ? kUpperLip : kElsewhere;
    }
  });
  return labels;
}

}  // namespace head_recon
