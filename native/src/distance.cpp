#include "head_recon/distance.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <vector>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

// A uniform double in [0, 1) from 53 random bits: unlike std::uniform_real_distribution,
// the same on every standard library.
double unit_uniform(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

}  // namespace

DistanceStats distance_stats(const Eigen::VectorXd& distances) {
  if (distances.size() == 0) throw InvalidInput("distance_stats: no distances (empty input)");
  std::vector<double> finite;
  finite.reserve(static_cast<std::size_t>(distances.size()));
  for (Eigen::Index i = 0; i < distances.size(); ++i) {
    const double d = distances[i];
    if (!(d >= 0)) {
      std::ostringstream msg;
      msg << "distance_stats: distance " << i << " is " << d << " (must be >= 0 or +inf)";
      throw InvalidInput(msg.str());
    }
    if (std::isfinite(d)) finite.push_back(d);
  }
  DistanceStats stats;
  stats.count = static_cast<Eigen::Index>(finite.size());
  if (finite.empty()) {
    const double inf = std::numeric_limits<double>::infinity();
    stats.mean = stats.rms = stats.p95 = stats.max = inf;
    return stats;
  }
  double sum = 0, sum2 = 0, max = 0;
  for (const double d : finite) {
    sum += d;
    sum2 += d * d;
    max = std::max(max, d);
  }
  const double n = static_cast<double>(finite.size());
  stats.mean = sum / n;
  stats.rms = std::sqrt(sum2 / n);
  stats.max = max;
  // Nearest rank ceil(0.95 n), in integers so that no rounding moves it.
  const std::size_t rank = (95 * finite.size() + 99) / 100 - 1;
  std::nth_element(finite.begin(), finite.begin() + static_cast<std::ptrdiff_t>(rank),
                   finite.end());
  stats.p95 = finite[rank];
  return stats;
}

Eigen::MatrixXd sample_surface(const Mesh& mesh, Eigen::Index count, unsigned seed) {
  validate_mesh(mesh, "sample_surface");
  if (mesh.is_point_cloud()) {
    throw InvalidInput("sample_surface: the mesh has no faces; a point cloud has no surface");
  }
  if (count < 0) throw InvalidInput("sample_surface: count must be >= 0");
  const Eigen::MatrixXi T = triangulate(mesh.F);
  std::vector<double> cumulative(static_cast<std::size_t>(T.rows()));
  double total = 0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d a = mesh.V.row(T(t, 0)), b = mesh.V.row(T(t, 1)), c = mesh.V.row(T(t, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative[static_cast<std::size_t>(t)] = total;
  }
  if (!(total > 0)) throw InvalidInput("sample_surface: every face has zero area");

  std::mt19937_64 engine(seed);
  Eigen::MatrixXd P(count, 3);
  for (Eigen::Index i = 0; i < count; ++i) {
    const double pick = unit_uniform(engine) * total;
    const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), pick);
    const Eigen::Index t = std::min<Eigen::Index>(it - cumulative.begin(), T.rows() - 1);
    // Uniform on the triangle: sqrt of the first variate spreads the points evenly by area.
    const double r = std::sqrt(unit_uniform(engine)), s = unit_uniform(engine);
    const Eigen::RowVector3d a = mesh.V.row(T(t, 0)), b = mesh.V.row(T(t, 1)),
                             c = mesh.V.row(T(t, 2));
    P.row(i) = (1 - r) * a + r * (1 - s) * b + r * s * c;
  }
  return P;
}

Eigen::VectorXd point_distances(const Eigen::MatrixXd& points, const ScanSurface& to) {
  return to.closest_points(points).distances;
}

DistanceStats one_way_distance(const Mesh& from, const ScanSurface& to,
                               const DistanceOptions& options) {
  validate_mesh(from, "one_way_distance: from");
  if (options.samples < 0) throw InvalidInput("one_way_distance: samples must be >= 0");
  if (options.samples == 0) {
    return distance_stats(to.closest_points(from.V, options.max_distance).distances);
  }
  if (from.is_point_cloud()) {
    throw InvalidInput(
        "one_way_distance: surface samples were asked of a point cloud; use samples = 0 to "
        "measure its points");
  }
  const Eigen::MatrixXd P = sample_surface(from, options.samples, options.seed);
  return distance_stats(to.closest_points(P, options.max_distance).distances);
}

TwoWayDistance two_way_distance(const Mesh& a, const Mesh& b, const DistanceOptions& options) {
  validate_mesh(a, "two_way_distance: a");
  validate_mesh(b, "two_way_distance: b");
  const ScanSurface surface_a(a.V, a.F);
  const ScanSurface surface_b(b.V, b.F);
  TwoWayDistance result;
  result.a_to_b = one_way_distance(a, surface_b, options);
  result.b_to_a = one_way_distance(b, surface_a, options);
  return result;
}

}  // namespace head_recon
