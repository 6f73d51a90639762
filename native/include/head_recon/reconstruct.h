#pragma once
// Surface construction (thesis 3.3): a point cloud becomes a triangle mesh by screened
// Poisson reconstruction (Open3D). Closing the holes of a scanned mesh is its own stage,
// fill_holes.h.

#include <Eigen/Core>
#include <limits>

#include "head_recon/mesh.h"

namespace head_recon {

/// How estimated normals are given a sign (normals passed in are used as given).
enum class NormalOrientation {
  /// Every normal points towards ReconstructOptions::viewpoint: right for a scan seen from
  /// one side (a front-only face scan), wrong for a scan that surrounds the head.
  towards_viewpoint,
  /// Signs propagated over a minimum spanning tree of tangent planes, then flipped as a
  /// whole so the normals point away from the centroid: for scans seen from all sides.
  consistent,
};

struct ReconstructOptions {
  /// Poisson octree depth; 0 chooses it from target_resolution and cell_factor (see
  /// reconstruct_surface).
  int depth = 0;
  /// Desired edge length in the scan's units; 0: 1/200 of the bounding-box diagonal (for a
  /// face scan, diagonal about 0.33 m, 1.65 mm: depth 8). fit_head gives the median facial
  /// edge of the fitted mesh (about 2 mm at subdivision 1) in the scan's units, and its
  /// cell_factor from FitOptions::cloud_cell_edges: finer cells hold detail the fit's
  /// vertices cannot sample.
  double target_resolution = 0.0;
  /// With depth 0, the finest Poisson cell may be up to this many target resolutions (> 0;
  /// 1: no coarser than the resolution). The trimming keeps the resolution itself.
  double cell_factor = 1.0;
  /// Deepest octree ever used; the thesis found 10 sufficient for head scans.
  int max_depth = 10;
  /// Vertices whose Poisson density (samples supporting them) is in this lowest quantile
  /// are removed; 0 keeps them all. In [0, 1).
  double density_trim_quantile = 0.02;
  /// Vertices farther than this from every input point are removed (Poisson closes the
  /// surface behind a front-only scan). 0: 1.5 times the target resolution or 3 times the
  /// mean spacing of the points, whichever is larger.
  double trim_distance = 0.0;
  /// Points are merged per voxel of this fraction of the finest Poisson cell (positions and
  /// normals averaged) before the solve; 0 keeps every point. In [0, 1]. More than one
  /// sample per finest cell adds splatting work, not detail: on the benchmark's 100k-point
  /// cloud 1 keeps 54k points, saves 0.15 s and fits as closely at depth 8 (at depth 7, 23k
  /// points fit worse than 88k merged per quarter cell).
  double merge_fraction = 1.0;
  /// Connected pieces with fewer triangles than this fraction of the largest piece are
  /// removed. In [0, 1].
  double min_component_fraction = 0.01;
  /// Where the scanner stood; NaN: in front of the cloud along +z, 10 bounding-box diagonals
  /// beyond its bounds (nearly parallel projection: every point facing +z faces it).
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  NormalOrientation orientation = NormalOrientation::towards_viewpoint;
  /// Neighbours used to estimate a normal by a local plane fit (>= 3).
  int normal_neighbours = 30;
  /// Threads for the Poisson solve; 0: all hardware threads, and never more than the
  /// hardware has. Open3D's solver uses OpenMP, whose idle threads spin between parallel
  /// loops unless the process was started with OMP_WAIT_POLICY=passive (libgomp reads it at
  /// start-up; setting it later has no effect): on a busy machine more than one thread can
  /// then be slower than one.
  int threads = 0;
};

struct ReconstructResult {
  Mesh mesh;                                  ///< triangles (#F by 3), vertex normals N
  int depth = 0;                              ///< octree depth used
  Eigen::Index merged_points = 0;             ///< points given to the Poisson solve
  double seconds_normals = 0.0;               ///< normal estimation and orientation
  double seconds_poisson = 0.0;               ///< Poisson solve and surface extraction
  double seconds_trim = 0.0;                  ///< density, distance and component trimming
  Eigen::Index removed_low_density = 0;       ///< vertices removed by the density quantile
  Eigen::Index removed_far = 0;               ///< vertices removed as far from every point
  Eigen::Index removed_small_components = 0;  ///< triangles removed in small pieces
};

/// Octree depth for a cloud of bounding-box largest side `extent`: the smallest depth d whose
/// finest cell, extent * 1.1 / 2^d (Poisson's cube is 1.1 times the bounding cube), is at
/// most target_resolution, clamped to [5, max_depth] (to max_depth if that is below 5).
/// Throws InvalidInput unless extent and target_resolution are finite and > 0 and
/// max_depth >= 1.
int poisson_depth_for_resolution(double extent, double target_resolution, int max_depth);

/// Triangle mesh through the points (#P by 3) by screened Poisson reconstruction.
/// normals: #P by 3 oriented normals, or empty to estimate them (a plane fit over
/// normal_neighbours points, oriented as options.orientation says). The Poisson surface is
/// closed; the parts with low sample density and the parts far from every input point are
/// removed, then small disconnected pieces. Throws InvalidInput for fewer than 100 points,
/// NaN/Inf, a normals matrix of another shape or with zero rows, points that are all
/// collinear or coplanar, or options out of range (depth > max_depth, negative values,
/// cell_factor not positive);
/// SolverError if Open3D fails or nothing is left after trimming.
ReconstructResult reconstruct_surface(const Eigen::MatrixXd& points,
                                      const Eigen::MatrixXd& normals = Eigen::MatrixXd(),
                                      const ReconstructOptions& options = {});

}  // namespace head_recon
