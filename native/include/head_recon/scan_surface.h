#pragma once
// The scan as a queryable surface: an Embree 3 BVH over its triangles, built once and then
// asked for many ray casts (feature-point back-projection, normal-ray fine fitting) and
// closest points (cylindrical-projection fitting, distance metrics). Embree works in single
// precision; every answer is refined on the double-precision triangles, so hit points,
// distances and barycentric coordinates are exact up to double rounding.

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace head_recon {

/// The process-wide Embree device. Created on first use, released with the last holder.
/// Embree reports errors through a callback registered once at creation; check() turns the
/// error of the last Embree call on the calling thread into a SolverError carrying Embree's
/// message, so an Embree failure never aborts the host application.
class EmbreeDevice {
 public:
  /// The shared device (created if no one holds it). Throws SolverError if Embree cannot
  /// create a device (e.g. an unsupported CPU).
  static std::shared_ptr<EmbreeDevice> shared();

  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  RTCDevice handle() const { return device_; }

  /// Throws SolverError("<what>: <Embree's message>") if the last Embree call made on this
  /// thread with this device failed; otherwise does nothing.
  void check(const std::string& what) const;

 private:
  EmbreeDevice();
  RTCDevice device_ = nullptr;
};

/// First hit of one ray. On a miss: hit false, triangle -1, distance +inf, the vectors NaN.
struct RayHit {
  bool hit = false;
  int triangle = -1;                                          ///< index into triangles()
  double distance = std::numeric_limits<double>::infinity();  ///< along the unit direction
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// (u, v): point = (1-u-v) a + u b + v c for the triangle's corners (a, b, c).
  Eigen::Vector2d barycentric = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// Unit geometric normal (b-a) x (c-a) / |...|, i.e. oriented by the triangle's winding.
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// First hits of #R rays, row r for ray r; misses as in RayHit.
struct RayHits {
  Eigen::Array<bool, Eigen::Dynamic, 1> hit;  ///< #R
  Eigen::VectorXi triangles;                  ///< #R, -1 for a miss
  Eigen::VectorXd distances;                  ///< #R, +inf for a miss
  Eigen::MatrixXd points;                     ///< #R by 3, NaN for a miss
  Eigen::MatrixXd barycentric;                ///< #R by 2 (u, v), NaN for a miss
  Eigen::MatrixXd normals;                    ///< #R by 3 unit geometric normals, NaN for a miss
};

/// Closest surface points of #Q query points, row q for query q. A query with no surface
/// within max_distance has triangle -1, distance +inf and NaN point and barycentric.
struct ClosestPoints {
  Eigen::MatrixXd points;       ///< #Q by 3
  Eigen::VectorXd distances;    ///< #Q Euclidean distances
  Eigen::VectorXi triangles;    ///< #Q indices into triangles(), -1 if none within reach
  Eigen::MatrixXd barycentric;  ///< #Q by 2 (u, v) as in RayHit
};

/// How much work the BVH build spends to make later queries fast.
enum class SurfaceBuild {
  /// Embree's high-quality (spatial-split) build: for a surface asked hundreds of thousands
  /// of queries. On 299k triangles it builds in 0.16 s of processor time and answers 1M
  /// closest-point queries about 10% faster than the low-quality build.
  many_queries,
  /// Embree's low-quality build: about 3 times faster to build (0.06 s on 299k triangles),
  /// for a surface asked a few thousand queries (back-projection, fine fitting).
  few_queries,
};

/// A triangle (or quad-dominant) mesh with an Embree BVH for ray casts and closest-point
/// queries. Build once, query many times; queries are const and may run concurrently.
/// Non-copyable (it owns the Embree scene), movable; a moved-from surface throws on use.
class ScanSurface {
 public:
  /// Builds the BVH over V (#V by 3) and F (#F by 3 triangles, or #F by 4 quad-dominant
  /// with -1 padding triangles; quads are split along the 0-2 diagonal). Throws
  /// InvalidInput if V is empty or holds NaN/Inf, if F has no faces (a point cloud cannot
  /// be queried: reconstruct a surface first) or out-of-range indices; SolverError if
  /// Embree fails. `build` trades build time against query time; answers are the same.
  explicit ScanSurface(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       SurfaceBuild build = SurfaceBuild::many_queries);

  ScanSurface(ScanSurface&&) noexcept = default;
  ScanSurface& operator=(ScanSurface&&) noexcept = default;
  ScanSurface(const ScanSurface&) = delete;
  ScanSurface& operator=(const ScanSurface&) = delete;
  ~ScanSurface() = default;

  /// First hit of the ray origin + t * direction/|direction| with t in [t_min, t_max].
  /// Throws InvalidInput for a zero or non-finite direction, a non-finite origin, or
  /// t_min < 0, t_min > t_max or NaN bounds.
  RayHit cast_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                  double t_min = 0.0, double t_max = std::numeric_limits<double>::infinity()) const;

  /// cast_ray for #R rays (origins and directions #R by 3), in parallel. Throws InvalidInput
  /// for mismatched shapes or any ray cast_ray rejects (the message names the row).
  RayHits cast_rays(const Eigen::MatrixXd& origins, const Eigen::MatrixXd& directions,
                    double t_min = 0.0,
                    double t_max = std::numeric_limits<double>::infinity()) const;

  /// Exact closest surface point of each query (#Q by 3) among the triangles within
  /// max_distance, in parallel. Throws InvalidInput if queries is not #Q by 3, holds
  /// NaN/Inf, or max_distance is negative or NaN.
  ClosestPoints closest_points(const Eigen::MatrixXd& queries,
                               double max_distance = std::numeric_limits<double>::infinity()) const;

  Eigen::Index n_vertices() const { return V_.rows(); }
  Eigen::Index n_triangles() const { return T_.rows(); }
  const Eigen::MatrixXd& vertices() const { return V_; }   ///< #V by 3, as given
  const Eigen::MatrixXi& triangles() const { return T_; }  ///< #T by 3
  /// #T: the row of the F given to the constructor that each triangle came from.
  const Eigen::VectorXi& face_of_triangle() const { return face_of_triangle_; }
  /// Axis-aligned bounds of the vertices.
  const Eigen::AlignedBox3d& bounds() const { return bounds_; }

 private:
  struct SceneRelease {
    void operator()(RTCScene scene) const;
  };
  using ScenePtr = std::unique_ptr<RTCSceneTy, SceneRelease>;

  void require_scene(const char* what) const;

  Eigen::MatrixXd V_;
  Eigen::MatrixXi T_;
  Eigen::VectorXi face_of_triangle_;
  Eigen::AlignedBox3d bounds_;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();  ///< Embree sees V - centre_ (floats)
  std::vector<double> corners_;  ///< 9 doubles per triangle: a, b, c, row-major
  std::vector<double> spheres_;  ///< 4 doubles per triangle: centre and radius of a sphere holding it
  std::shared_ptr<EmbreeDevice> device_;
  ScenePtr scene_;
};

}  // namespace head_recon
