#include "head_recon/reconstruct.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <future>
#include <memory>
#include <sstream>
#include <thread>
#include <utility>

#include "head_recon/exceptions.h"
#include "head_recon/parallel.h"

#include "disjoint_sets.h"

namespace head_recon {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Open3D prints to stdout at its default verbosity; while one of our calls runs it may only
// report errors (which it throws, and we rethrow as SolverError).
class QuietOpen3D {
 public:
  QuietOpen3D() : previous_(open3d::utility::GetVerbosityLevel()) {
    open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  }
  ~QuietOpen3D() { open3d::utility::SetVerbosityLevel(previous_); }
  QuietOpen3D(const QuietOpen3D&) = delete;
  QuietOpen3D& operator=(const QuietOpen3D&) = delete;

 private:
  open3d::utility::VerbosityLevel previous_;
};

void check_finite(const Eigen::MatrixXd& M, const char* what) {
  if (!M.allFinite()) {
    throw InvalidInput(std::string("reconstruct_surface: ") + what + " hold NaN or Inf");
  }
}

void validate_reconstruct(const Eigen::MatrixXd& points, const Eigen::MatrixXd& normals,
                          const ReconstructOptions& options) {
  if (points.cols() != 3) {
    std::ostringstream msg;
    msg << "reconstruct_surface: points must be #P by 3, got " << points.rows() << " by "
        << points.cols();
    throw InvalidInput(msg.str());
  }
  if (points.rows() < 100) {
    std::ostringstream msg;
    msg << "reconstruct_surface: too few points to reconstruct a surface (" << points.rows()
        << ", need at least 100)";
    throw InvalidInput(msg.str());
  }
  check_finite(points, "points");
  if (normals.size() > 0) {
    if (normals.rows() != points.rows() || normals.cols() != 3) {
      std::ostringstream msg;
      msg << "reconstruct_surface: normals must be empty or " << points.rows() << " by 3, got "
          << normals.rows() << " by " << normals.cols();
      throw InvalidInput(msg.str());
    }
    check_finite(normals, "normals");
    if ((normals.rowwise().norm().array() <= 0.0).any()) {
      throw InvalidInput("reconstruct_surface: normals include a zero vector");
    }
  }
  if (options.max_depth < 1 || options.max_depth > 16) {
    throw InvalidInput("reconstruct_surface: max_depth must be in [1, 16]");
  }
  if (options.depth < 0 || options.depth > options.max_depth) {
    throw InvalidInput("reconstruct_surface: depth must be 0 (automatic) or in [1, max_depth]");
  }
  if (!(options.target_resolution >= 0.0) || !std::isfinite(options.target_resolution)) {
    throw InvalidInput("reconstruct_surface: target_resolution must be finite and >= 0");
  }
  if (!(options.cell_factor > 0.0) || !std::isfinite(options.cell_factor)) {
    throw InvalidInput("reconstruct_surface: cell_factor must be finite and > 0");
  }
  if (!(options.trim_distance >= 0.0) || !std::isfinite(options.trim_distance)) {
    throw InvalidInput("reconstruct_surface: trim_distance must be finite and >= 0");
  }
  if (!(options.density_trim_quantile >= 0.0 && options.density_trim_quantile < 1.0)) {
    throw InvalidInput("reconstruct_surface: density_trim_quantile must be in [0, 1)");
  }
  if (!(options.merge_fraction >= 0.0 && options.merge_fraction <= 1.0)) {
    throw InvalidInput("reconstruct_surface: merge_fraction must be in [0, 1]");
  }
  if (!(options.min_component_fraction >= 0.0 && options.min_component_fraction <= 1.0)) {
    throw InvalidInput("reconstruct_surface: min_component_fraction must be in [0, 1]");
  }
  if (options.normal_neighbours < 3) {
    throw InvalidInput("reconstruct_surface: normal_neighbours must be >= 3");
  }
  if (options.threads < 0) throw InvalidInput("reconstruct_surface: threads must be >= 0");
  const bool viewpoint_nan = options.viewpoint.array().isNaN().all();
  if (!viewpoint_nan && !options.viewpoint.allFinite()) {
    throw InvalidInput(
        "reconstruct_surface: viewpoint must be finite (or all NaN for the default)");
  }

  // Poisson needs a volume: a cloud on one line or one plane has no inside.
  const Eigen::RowVector3d mean = points.colwise().mean();
  const Eigen::MatrixXd centred = points.rowwise() - mean;
  const Eigen::Matrix3d covariance = centred.transpose() * centred / double(points.rows());
  const Eigen::Vector3d spread =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  constexpr double degenerate = 1e-12;  // variance ratio: exact collinearity/coplanarity only
  if (!(spread(2) > 0.0) || spread(1) <= degenerate * spread(2)) {
    throw InvalidInput("reconstruct_surface: the points are all collinear (or coincide)");
  }
  if (spread(0) <= degenerate * spread(2)) {
    throw InvalidInput("reconstruct_surface: the points are all coplanar");
  }
}

// Normals of the cloud: the given ones, or estimated and oriented as the options say.
void set_normals(open3d::geometry::PointCloud& cloud, const Eigen::MatrixXd& normals,
                 const Eigen::Vector3d& viewpoint, const ReconstructOptions& options) {
  if (normals.size() > 0) {
    cloud.normals_.resize(cloud.points_.size());
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
      cloud.normals_[i] = normals.row(i).transpose().normalized();
    }
    return;
  }
  cloud.EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(options.normal_neighbours));
  if (options.orientation == NormalOrientation::towards_viewpoint) {
    cloud.OrientNormalsTowardsCameraLocation(viewpoint);
    return;
  }
  cloud.OrientNormalsConsistentTangentPlane(static_cast<size_t>(options.normal_neighbours));
  const Eigen::Vector3d centroid = cloud.GetCenter();
  double outward = 0.0;
  for (size_t i = 0; i < cloud.points_.size(); ++i) {
    outward += cloud.normals_[i].dot(cloud.points_[i] - centroid);
  }
  if (outward < 0.0) {
    for (auto& n : cloud.normals_) n = -n;
  }
}

// Threads for Open3D's Poisson solve: 0 means all hardware threads, and more than the
// hardware has are not used (Open3D 0.16 crashes when asked for more).
int poisson_threads(int requested) {
  const int hardware = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return requested <= 0 ? hardware : std::min(requested, hardware);
}

// Connected component of every triangle (triangles sharing a corner are connected), as an
// index in [0, #triangles): union-find over the corners, linear in the triangle count.
// Open3D's ClusterConnectedTriangles (edge adjacency through a hash map) took 0.19 s of
// the 0.27 s trimming on a 200k-triangle Poisson surface.
std::vector<int> triangle_components(const std::vector<Eigen::Vector3i>& triangles, size_t n_vertices) {
  DisjointSets sets(n_vertices);
  for (const Eigen::Vector3i& t : triangles)
    for (int k = 1; k < 3; ++k)
      sets.unite(static_cast<std::uint32_t>(t(0)), static_cast<std::uint32_t>(t(k)));
  std::vector<int> label(n_vertices, -1), component(triangles.size());
  int next = 0;
  for (size_t i = 0; i < triangles.size(); ++i) {
    int& l = label[sets.find(static_cast<std::uint32_t>(triangles[i](0)))];
    if (l < 0) l = next++;
    component[i] = l;
  }
  return component;
}

}  // namespace

int poisson_depth_for_resolution(double extent, double target_resolution, int max_depth) {
  if (!(extent > 0.0) || !std::isfinite(extent)) {
    throw InvalidInput("poisson_depth_for_resolution: extent must be finite and > 0");
  }
  if (!(target_resolution > 0.0) || !std::isfinite(target_resolution)) {
    throw InvalidInput("poisson_depth_for_resolution: target_resolution must be finite and > 0");
  }
  if (max_depth < 1) throw InvalidInput("poisson_depth_for_resolution: max_depth must be >= 1");
  constexpr int min_depth = 5;
  const double cube = extent * 1.1;
  int depth = 1;
  while (depth < max_depth && cube / std::ldexp(1.0, depth) > target_resolution) ++depth;
  return std::min(std::max(depth, min_depth), max_depth);
}

ReconstructResult reconstruct_surface(const Eigen::MatrixXd& points, const Eigen::MatrixXd& normals,
                                      const ReconstructOptions& options) {
  validate_reconstruct(points, normals, options);
  QuietOpen3D quiet;
  ReconstructResult result;

  const Eigen::Vector3d lo = points.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = points.colwise().maxCoeff().transpose();
  const double diagonal = (hi - lo).norm();
  const double extent = (hi - lo).maxCoeff();
  const double resolution =
      options.target_resolution > 0.0 ? options.target_resolution : diagonal / 200.0;
  result.depth = options.depth > 0
                     ? options.depth
                     : poisson_depth_for_resolution(extent, options.cell_factor * resolution, options.max_depth);
  Eigen::Vector3d viewpoint = options.viewpoint;
  if (viewpoint.array().isNaN().all()) {
    viewpoint = 0.5 * (lo + hi);
    viewpoint.z() = hi.z() + 10.0 * diagonal;
  }

  open3d::geometry::PointCloud cloud;
  cloud.points_.resize(static_cast<size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) cloud.points_[i] = points.row(i).transpose();

  // The k-d tree over the input points and their mean spacing (the trimming's measures)
  // depend on the points alone: they are found on a second thread during the Poisson
  // solve, which runs on one.
  std::future<std::pair<std::shared_ptr<open3d::geometry::KDTreeFlann>, double>> points_tree =
      std::async(std::launch::async, [&cloud, &options] {
        auto tree = std::make_shared<open3d::geometry::KDTreeFlann>(cloud);
        double mean_spacing = 0.0;
        if (options.trim_distance <= 0.0) {
          const std::ptrdiff_t n_points = static_cast<std::ptrdiff_t>(cloud.points_.size());
          std::vector<int> index;
          std::vector<double> distance2;
          for (std::ptrdiff_t i = 0; i < n_points; ++i)
            if (tree->SearchKNN(cloud.points_[i], 2, index, distance2) == 2)
              mean_spacing += std::sqrt(distance2[1]);
          mean_spacing /= double(n_points);
        }
        return std::make_pair(tree, mean_spacing);
      });

  std::shared_ptr<open3d::geometry::TriangleMesh> surface;
  std::vector<double> density;
  auto start = Clock::now();
  try {
    set_normals(cloud, normals, viewpoint, options);
    result.seconds_normals = seconds_since(start);
    start = Clock::now();
    // Points closer together than the finest cells add splatting work, not detail: they
    // are merged per voxel (positions and normals averaged) before the solve.
    std::shared_ptr<open3d::geometry::PointCloud> merged;
    if (options.merge_fraction > 0.0) {
      const double cell = 1.1 * extent / std::ldexp(1.0, result.depth);
      merged = cloud.VoxelDownSample(options.merge_fraction * cell);
      for (auto& n : merged->normals_) n.normalize();
      result.merged_points = static_cast<Eigen::Index>(merged->points_.size());
    } else {
      result.merged_points = static_cast<Eigen::Index>(cloud.points_.size());
    }
    std::tie(surface, density) = open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
        merged ? *merged : cloud, static_cast<size_t>(result.depth), 0.0f, 1.1f, false,
        poisson_threads(options.threads));
  } catch (const std::exception& error) {
    throw SolverError(std::string("reconstruct_surface: Open3D failed: ") + error.what());
  }
  result.seconds_poisson = seconds_since(start);
  if (!surface || surface->triangles_.empty()) {
    throw SolverError("reconstruct_surface: Poisson reconstruction returned an empty mesh");
  }

  start = Clock::now();
  try {
    // One k-d tree over the input points gives both their spacing and each Poisson
    // vertex's distance to them; the low-density and the far vertices go in one pass.
    const size_t n_vertices = surface->vertices_.size();
    std::vector<bool> remove(n_vertices, false);
    if (options.density_trim_quantile > 0.0 && density.size() == n_vertices) {
      std::vector<double> sorted = density;
      const size_t k =
          static_cast<size_t>(options.density_trim_quantile * double(sorted.size() - 1));
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k),
                       sorted.end());
      const double threshold = sorted[k];
      for (size_t v = 0; v < n_vertices; ++v) remove[v] = density[v] < threshold;
      result.removed_low_density = std::count(remove.begin(), remove.end(), true);
    }

    const auto [tree_pointer, mean_spacing] = points_tree.get();
    const open3d::geometry::KDTreeFlann& tree = *tree_pointer;
    const double trim =
        options.trim_distance > 0.0 ? options.trim_distance : std::max(1.5 * resolution, 3.0 * mean_spacing);
    std::vector<char> far(n_vertices, 0);
    parallel_for(static_cast<std::ptrdiff_t>(n_vertices), [&](std::ptrdiff_t begin,
                                                               std::ptrdiff_t end) {
      std::vector<int> index;
      std::vector<double> distance2;
      for (std::ptrdiff_t v = begin; v < end; ++v) {
        if (remove[v]) continue;
        far[v] = tree.SearchKNN(surface->vertices_[v], 1, index, distance2) == 1 &&
                 std::sqrt(distance2[0]) > trim;
      }
    });
    for (size_t v = 0; v < n_vertices; ++v) {
      if (!far[v]) continue;
      remove[v] = true;
      ++result.removed_far;
    }
    surface->RemoveVerticesByMask(remove);

    if (!surface->triangles_.empty() && options.min_component_fraction > 0.0) {
      const std::vector<int> cluster = triangle_components(surface->triangles_, surface->vertices_.size());
      std::vector<size_t> cluster_size(surface->triangles_.size(), 0);
      for (int c : cluster) ++cluster_size[static_cast<size_t>(c)];
      const size_t largest = *std::max_element(cluster_size.begin(), cluster_size.end());
      const double keep = options.min_component_fraction * double(largest);
      std::vector<bool> small(cluster.size());
      for (size_t t = 0; t < cluster.size(); ++t)
        small[t] = double(cluster_size[static_cast<size_t>(cluster[t])]) < keep;
      result.removed_small_components = std::count(small.begin(), small.end(), true);
      surface->RemoveTrianglesByMask(small);
    }
    surface->RemoveUnreferencedVertices();
  } catch (const std::exception& error) {
    throw SolverError(std::string("reconstruct_surface: Open3D failed while trimming: ") +
                      error.what());
  }
  result.seconds_trim = seconds_since(start);
  if (surface->triangles_.empty()) {
    throw SolverError("reconstruct_surface: nothing is left after trimming the Poisson surface");
  }

  Mesh& mesh = result.mesh;
  mesh.V.resize(static_cast<Eigen::Index>(surface->vertices_.size()), 3);
  for (size_t v = 0; v < surface->vertices_.size(); ++v)
    mesh.V.row(v) = surface->vertices_[v].transpose();
  mesh.F.resize(static_cast<Eigen::Index>(surface->triangles_.size()), 3);
  for (size_t t = 0; t < surface->triangles_.size(); ++t)
    mesh.F.row(t) = surface->triangles_[t].transpose();
  mesh.N = vertex_normals(mesh.V, mesh.F);
  return result;
}

}  // namespace head_recon
