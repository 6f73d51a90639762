#include "head_recon/feature_points.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <utility>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

void check_points(const Eigen::MatrixXd& points, Eigen::Index rows, const std::string& what) {
  if (points.cols() != 3 || (rows >= 0 && points.rows() != rows)) {
    std::ostringstream msg;
    msg << what << ": points must be " << (rows >= 0 ? std::to_string(rows) : "#P") << " by 3, got "
        << points.rows() << " by " << points.cols();
    throw InvalidInput(msg.str());
  }
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite()) {
      throw InvalidInput(what + ": point " + std::to_string(i) + " is not finite (NaN or Inf)");
    }
  }
}

Eigen::Vector2d front(const Eigen::Vector3d& p) { return {p.x(), p.y()}; }
Eigen::Vector2d side(const Eigen::Vector3d& p) { return {p.z(), p.y()}; }

}  // namespace

Eigen::Vector4d two_point_affine(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                                 const Eigen::Vector2d& q1, const Eigen::Vector2d& q2) {
  if (!p1.allFinite() || !p2.allFinite() || !q1.allFinite() || !q2.allFinite()) {
    throw InvalidInput("two_point_affine: the points must be finite");
  }
  // Subtracting the first pair's equations from the second's leaves, for d = p2 - p1 and
  // e = q2 - q1: e.x = a d.x + b d.y, e.y = a d.y - b d.x.
  const Eigen::Vector2d d = p2 - p1, e = q2 - q1;
  const double dd = d.squaredNorm();
  if (dd == 0.0) throw InvalidInput("two_point_affine: the two control points coincide");
  const double a = (d.x() * e.x() + d.y() * e.y()) / dd;
  const double b = (d.y() * e.x() - d.x() * e.y()) / dd;
  const double c = q1.x() - a * p1.x() - b * p1.y();
  const double f = q1.y() + b * p1.x() - a * p1.y();
  const Eigen::Vector4d map(a, b, c, f);
  if (!map.allFinite()) throw InvalidInput("two_point_affine: the control points are too close");
  return map;
}

Eigen::Vector2d apply_two_point_affine(const Eigen::Vector4d& map, const Eigen::Vector2d& p) {
  return {map[0] * p.x() + map[1] * p.y() + map[2], -map[1] * p.x() + map[0] * p.y() + map[3]};
}

Eigen::MatrixXd derive_feature_points(const HeadTemplate& t, const Landmarks& key_points) {
  for (const auto& [name, p] : key_points.points) {
    if (!t.has_point(name))
      throw InvalidInput("derive_feature_points: unknown landmark \"" + name + "\"");
    if (!p.allFinite())
      throw InvalidInput("derive_feature_points: landmark \"" + name + "\" is not finite");
  }
  std::string missing;
  for (const FeaturePoint& p : t.points) {
    if (p.key && !key_points.points.count(p.name))
      missing += (missing.empty() ? "" : ", ") + p.name;
  }
  if (!missing.empty()) {
    throw InvalidInput("derive_feature_points: missing key points: " + missing +
                       " (complete_key_points estimates those it can)");
  }
  auto given = [&](const std::string& name) -> const Eigen::Vector3d& {
    return key_points.points.at(name);
  };
  auto templ = [&](const std::string& name) -> const Eigen::Vector3d& {
    return t.points[static_cast<std::size_t>(t.index_of(name))].position;
  };
  Eigen::MatrixXd out(static_cast<Eigen::Index>(t.points.size()), 3);
  for (const FeaturePoint& p : t.points) {
    if (p.key) {
      out.row(p.index) = given(p.name).transpose();
      continue;
    }
    for (const auto& [pair, view] :
         {std::pair{&p.front_drivers, "front"}, std::pair{&p.side_drivers, "side"}}) {
      const Eigen::Vector3d d = given((*pair)[1]) - given((*pair)[0]);
      const double gap =
          std::string(view) == "front" ? front(d).squaredNorm() : side(d).squaredNorm();
      if (gap == 0.0) {
        throw InvalidInput("derive_feature_points: key points \"" + (*pair)[0] + "\" and \"" +
                           (*pair)[1] + "\" (drivers of \"" + p.name + "\") coincide in the " +
                           view + " view");
      }
    }
    Eigen::Vector4d front_map, side_map;
    try {
      front_map =
          two_point_affine(front(templ(p.front_drivers[0])), front(templ(p.front_drivers[1])),
                           front(given(p.front_drivers[0])), front(given(p.front_drivers[1])));
      side_map = two_point_affine(side(templ(p.side_drivers[0])), side(templ(p.side_drivers[1])),
                                  side(given(p.side_drivers[0])), side(given(p.side_drivers[1])));
    } catch (const InvalidInput& e) {
      throw InvalidInput("derive_feature_points: drivers of \"" + p.name + "\": " + e.what());
    }
    const Eigen::Vector2d xy = apply_two_point_affine(front_map, front(p.position));
    const Eigen::Vector2d zy = apply_two_point_affine(side_map, side(p.position));
    out.row(p.index) << xy.x(), 0.5 * (xy.y() + zy.y()), zy.x();
  }
  return out;
}

Backprojection backproject(const Eigen::MatrixXd& points, const ScanSurface& scan,
                           const BackprojectOptions& options) {
  check_points(points, -1, "backproject");
  if (!options.view_direction.allFinite() || options.view_direction.norm() == 0.0) {
    throw InvalidInput("backproject: the view direction must be finite and non-zero");
  }
  if (!(options.max_distance >= 0.0)) throw InvalidInput("backproject: max_distance must be >= 0");
  const Eigen::Vector3d dir = options.view_direction.normalized();
  // Every ray starts on a plane in front of the scan's bounds (along the view), so the
  // first hit is the surface the view sees at the point's place.
  const Eigen::AlignedBox3d& box = scan.bounds();
  double nearest = std::numeric_limits<double>::infinity();
  for (int corner = 0; corner < 8; ++corner) {
    nearest = std::min(nearest,
                       dir.dot(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner))));
  }
  const double margin = 1e-3 * box.diagonal().norm() + 1e-9;
  const Eigen::Index n = points.rows();
  Eigen::MatrixXd origins(n, 3), directions(n, 3);
  Eigen::VectorXd behind(n);  // distance from each origin to its point along the ray
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d p = points.row(i).transpose();
    behind[i] = std::max(0.0, dir.dot(p) - nearest) + margin;
    origins.row(i) = (p - behind[i] * dir).transpose();
    directions.row(i) = dir.transpose();
  }
  const RayHits hits = scan.cast_rays(origins, directions);
  Backprojection result;
  result.points = points;
  result.hit.setConstant(n, false);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!hits.hit[i] || std::abs(hits.distances[i] - behind[i]) > options.max_distance) continue;
    result.points.row(i) = hits.points.row(i);
    result.hit[i] = true;
  }
  return result;
}

Eigen::MatrixXd back_of_head_points(const HeadTemplate& t,
                                    const Eigen::MatrixXd& generic_side_view_points,
                                    double proportion) {
  const Eigen::MatrixXd& given = generic_side_view_points;
  check_points(given, static_cast<Eigen::Index>(t.points.size()), "back_of_head_points");
  if (!std::isfinite(proportion) || proportion < 0.0) {
    throw InvalidInput("back_of_head_points: proportion must be finite and >= 0");
  }
  if (t.back_points.empty()) {
    throw InvalidInput("back_of_head_points: the template " + t.json_path +
                       " has no back_of_head_points");
  }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(t.back_points.size()), 3);
  for (std::size_t i = 0; i < t.back_points.size(); ++i) {
    const BackPoint& b = t.back_points[i];
    const int ref = t.index_of(b.reference);
    const Eigen::Vector3d ref_template = t.points[static_cast<std::size_t>(ref)].position;
    const Eigen::Vector3d ref_given = given.row(ref).transpose();
    double sum_given = 0.0, sum_template = 0.0;
    for (const int k : t.key_indices()) {
      if (k == ref) continue;
      sum_given += (side(given.row(k).transpose()) - side(ref_given)).norm();
      sum_template +=
          (side(t.points[static_cast<std::size_t>(k)].position) - side(ref_template)).norm();
    }
    if (!(sum_given > 0.0) || !(sum_template > 0.0)) {
      throw InvalidInput("back_of_head_points: the key points coincide with \"" + b.reference +
                         "\" in the side view; no proportion can be measured");
    }
    const double scale = 1.0 + proportion * (sum_given / sum_template - 1.0);
    const Eigen::Vector2d zy = side(ref_given) + scale * (side(b.position) - side(ref_template));
    out.row(static_cast<Eigen::Index>(i)) << ref_given.x(), zy.y(), zy.x();
  }
  return out;
}

Eigen::MatrixXd mirror_edit(const HeadTemplate& t, const Eigen::MatrixXd& points,
                            const std::vector<std::string>& edited, double mirror_x) {
  check_points(points, static_cast<Eigen::Index>(t.points.size()), "mirror_edit");
  if (!std::isfinite(mirror_x)) throw InvalidInput("mirror_edit: mirror_x must be finite");
  const std::set<std::string> names(edited.begin(), edited.end());
  Eigen::MatrixXd out = points;
  for (const std::string& name : names) {
    const FeaturePoint& p = t.points[static_cast<std::size_t>(t.index_of(name))];
    if (p.mirror == p.name) continue;
    if (names.count(p.mirror)) {
      throw InvalidInput("mirror_edit: \"" + p.name + "\" and its mirror \"" + p.mirror +
                         "\" are both edited; edit one side");
    }
    const int m = t.index_of(p.mirror);
    out.row(m) = points.row(p.index);
    out(m, 0) = 2.0 * mirror_x - points(p.index, 0);
  }
  return out;
}

}  // namespace head_recon
