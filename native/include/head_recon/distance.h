#pragma once
// Surface distances for the measure stage: scan -> result and result -> scan, as mean, RMS,
// P95 and max, in the units of the input.

#include <Eigen/Core>
#include <limits>

#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace head_recon {

/// Summary of a set of distances. count is the number of finite distances the figures
/// describe; entries that are +inf (no surface within reach) are left out of all of them.
struct DistanceStats {
  Eigen::Index count = 0;
  double mean = 0;
  double rms = 0;
  double p95 = 0;  ///< nearest-rank 95th percentile
  double max = 0;
};

/// Mean, RMS, nearest-rank P95 and max of the finite entries of distances (#D). If no entry
/// is finite, count is 0 and the figures are +inf. Throws InvalidInput if distances is
/// empty or holds NaN or negative values.
DistanceStats distance_stats(const Eigen::VectorXd& distances);

/// count points drawn uniformly by area from the faces of mesh (#count by 3), the same
/// points for the same seed on every platform. Throws InvalidInput if the mesh is invalid,
/// has no faces or only zero-area faces, or count is negative.
Eigen::MatrixXd sample_surface(const Mesh& mesh, Eigen::Index count, unsigned seed = 1);

struct DistanceOptions {
  /// Points measured on the `from` mesh: 0 uses its vertices (works for point clouds too),
  /// n > 0 samples n points uniformly by area on its faces.
  Eigen::Index samples = 0;
  unsigned seed = 1;  ///< seed of the surface samples
  /// Points farther than this from the target count as having no surface behind them and
  /// are left out of the stats (the count says how many remained).
  double max_distance = std::numeric_limits<double>::infinity();
};

/// Distance of each point (#P by 3) to the closest point of `to` (#P). Throws InvalidInput
/// if points is not #P by 3 or holds NaN/Inf.
Eigen::VectorXd point_distances(const Eigen::MatrixXd& points, const ScanSurface& to);

/// Stats of the distances from `from` (its vertices, or surface samples per options) to
/// the closest points of `to`. Throws InvalidInput if `from` is invalid, or sampling is
/// asked of a point cloud, or max_distance is negative.
DistanceStats one_way_distance(const Mesh& from, const ScanSurface& to,
                               const DistanceOptions& options = {});

/// Distances in both directions between two meshes.
struct TwoWayDistance {
  DistanceStats a_to_b;
  DistanceStats b_to_a;
};

/// one_way_distance from a to b and from b to a, with the same options. Both meshes must
/// have faces (each is the target once); throws InvalidInput otherwise.
TwoWayDistance two_way_distance(const Mesh& a, const Mesh& b, const DistanceOptions& options = {});

}  // namespace head_recon
