#include "head_recon/scan_surface.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <sstream>
#include <utility>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"

namespace head_recon {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ----- Embree device and handles ---------------------------------------------------------

const char* error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "unrecognised error";
}

// Embree calls the error function on the thread whose call failed; the message waits there
// until EmbreeDevice::check() on the same thread turns it into an exception.
std::string& pending_error_message() {
  thread_local std::string message;
  return message;
}

void record_embree_error(void*, RTCError code, const char* text) {
  pending_error_message() = std::string(error_name(code)) + (text ? std::string(": ") + text : "");
}

struct GeometryRelease {
  void operator()(RTCGeometry geometry) const { rtcReleaseGeometry(geometry); }
};
using GeometryPtr = std::unique_ptr<RTCGeometryTy, GeometryRelease>;

// ----- exact point-triangle closest point --------------------------------------------------

struct TrianglePoint {
  Eigen::Vector3d point;
  double u, v;  // point = a + u (b - a) + v (c - a)
};

TrianglePoint closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b, double& s) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return {a + s * ab, 0.0, 0.0};
}

// Closest point of a (possibly degenerate) triangle to p when the Voronoi-region test has
// no interior: the best of the three edges.
TrianglePoint closest_on_edges(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                               const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  double s_ab, s_ac, s_bc;
  TrianglePoint on_ab = closest_on_segment(p, a, b, s_ab);
  TrianglePoint on_ac = closest_on_segment(p, a, c, s_ac);
  TrianglePoint on_bc = closest_on_segment(p, b, c, s_bc);
  on_ab.u = s_ab;
  on_ab.v = 0;
  on_ac.u = 0;
  on_ac.v = s_ac;
  on_bc.u = 1 - s_bc;
  on_bc.v = s_bc;
  const double d_ab = (on_ab.point - p).squaredNorm();
  const double d_ac = (on_ac.point - p).squaredNorm();
  const double d_bc = (on_bc.point - p).squaredNorm();
  if (d_ab <= d_ac && d_ab <= d_bc) return on_ab;
  return d_ac <= d_bc ? on_ac : on_bc;
}

// Ericson, Real-Time Collision Detection, 5.1.5: classify p against the Voronoi regions of
// the triangle's vertices, edges and face.
TrianglePoint closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {a, 0, 0};

  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {b, 1, 0};

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double s = d1 - d3 > 0 ? d1 / (d1 - d3) : 0.0;
    return {a + s * ab, s, 0};
  }

  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {c, 0, 1};

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double s = d2 - d6 > 0 ? d2 / (d2 - d6) : 0.0;
    return {a + s * ac, 0, s};
  }

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    const double denom = (d4 - d3) + (d5 - d6);
    const double s = denom > 0 ? (d4 - d3) / denom : 0.0;
    return {b + s * (c - b), 1 - s, s};
  }

  const double sum = va + vb + vc;
  if (!(sum > 0)) return closest_on_edges(p, a, b, c);
  const double u = vb / sum, v = vc / sum;
  return {a + u * ab + v * ac, u, v};
}

// ----- closest-point query state ----------------------------------------------------------

struct PointQueryState {
  const double* corners;  // 9 doubles per triangle
  const double* spheres;  // 4 doubles per triangle: a centre and a radius that bound it
  double pad;             // float rounding of Embree's bounds, added to the search radius
  Eigen::Vector3d query;  // in the caller's coordinates
  double best_d2;
  double best_d;          // sqrt(best_d2), +inf while there is no bound
  int best = -1;
  TrianglePoint best_point;
};

float radius_for(double distance, double pad) {
  if (!std::isfinite(distance)) return std::numeric_limits<float>::infinity();
  return std::nextafter(static_cast<float>(distance + pad), std::numeric_limits<float>::infinity());
}

bool visit_triangle(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<PointQueryState*>(args->userPtr);
  if (state->best_d < std::numeric_limits<double>::infinity()) {
    // The triangle lies in its bounding sphere: beyond best_d + radius it cannot be closer.
    const double* sphere = state->spheres + 4 * static_cast<std::size_t>(args->primID);
    const double reach = state->best_d + sphere[3];
    const double dx = state->query.x() - sphere[0], dy = state->query.y() - sphere[1],
                 dz = state->query.z() - sphere[2];
    if (dx * dx + dy * dy + dz * dz > reach * reach) return false;
  }
  const double* t = state->corners + 9 * static_cast<std::size_t>(args->primID);
  const Eigen::Map<const Eigen::Vector3d> a(t), b(t + 3), c(t + 6);
  const TrianglePoint q = closest_on_triangle(state->query, a, b, c);
  const double d2 = (q.point - state->query).squaredNorm();
  const bool closer = d2 < state->best_d2 || (state->best < 0 && d2 <= state->best_d2);
  if (!closer) return false;
  state->best_d2 = d2;
  state->best_d = std::sqrt(d2);
  state->best = static_cast<int>(args->primID);
  state->best_point = q;
  const float radius = radius_for(state->best_d, state->pad);
  if (radius < args->query->radius) {
    args->query->radius = radius;
    return true;
  }
  return false;
}

// Spreads the low 10 bits of x to every third bit.
std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x3ff;
  x = (x | (x << 16)) & 0x30000ff;
  x = (x | (x << 8)) & 0x300f00f;
  x = (x | (x << 4)) & 0x30c30c3;
  x = (x | (x << 2)) & 0x9249249;
  return x;
}

// Query indices along a Morton (Z-order) curve over the queries' bounding box, so that
// consecutive queries are near each other: the BVH nodes they visit stay in cache and each
// query can start from the previous one's closest triangle.
std::vector<std::uint32_t> spatial_order(const Eigen::MatrixXd& Q) {
  if (Q.rows() == 0) return {};
  const Eigen::RowVector3d lo = Q.colwise().minCoeff(), hi = Q.colwise().maxCoeff();
  const double extent = (hi - lo).maxCoeff();
  const double scale = extent > 0 ? 1023.0 / extent : 0.0;
  std::vector<std::uint64_t> keys(static_cast<std::size_t>(Q.rows()));
  parallel_for(Q.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t q = begin; q < end; ++q) {
      std::uint64_t code = 0;
      for (int k = 0; k < 3; ++k) {
        code |= spread_bits(static_cast<std::uint64_t>((Q(q, k) - lo[k]) * scale)) << k;
      }
      keys[static_cast<std::size_t>(q)] = (code << 32) | static_cast<std::uint64_t>(q);
    }
  });
  // Sort one slice per worker in parallel, then merge the sorted slices.
  const std::ptrdiff_t slices = std::min<std::ptrdiff_t>(worker_count(), Q.rows());
  std::vector<std::size_t> edges(static_cast<std::size_t>(slices) + 1);
  for (std::ptrdiff_t i = 0; i <= slices; ++i) {
    edges[static_cast<std::size_t>(i)] = keys.size() * static_cast<std::size_t>(i) / slices;
  }
  parallel_for(
      slices,
      [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        for (std::ptrdiff_t i = begin; i < end; ++i) {
          std::sort(keys.begin() + edges[i], keys.begin() + edges[i + 1]);
        }
      },
      1);
  for (std::ptrdiff_t i = 1; i < slices; ++i) {
    std::inplace_merge(keys.begin(), keys.begin() + edges[i], keys.begin() + edges[i + 1]);
  }
  std::vector<std::uint32_t> order(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) order[i] = static_cast<std::uint32_t>(keys[i]);
  return order;
}

void require_rows3(const Eigen::MatrixXd& M, const char* what) {
  if (M.cols() != 3) {
    std::ostringstream msg;
    msg << what << " must be #N by 3, got " << M.rows() << " by " << M.cols();
    throw InvalidInput(msg.str());
  }
}

}  // namespace

// ----- EmbreeDevice ------------------------------------------------------------------------

EmbreeDevice::EmbreeDevice() {
  device_ = rtcNewDevice(nullptr);
  if (!device_) {
    throw SolverError(std::string("Embree: cannot create a device (") +
                      error_name(rtcGetDeviceError(nullptr)) + ")");
  }
  rtcSetDeviceErrorFunction(device_, &record_embree_error, nullptr);
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

std::shared_ptr<EmbreeDevice> EmbreeDevice::shared() {
  static std::mutex mutex;
  static std::weak_ptr<EmbreeDevice> current;
  std::lock_guard<std::mutex> lock(mutex);
  std::shared_ptr<EmbreeDevice> device = current.lock();
  if (!device) {
    device.reset(new EmbreeDevice());
    current = device;
  }
  return device;
}

void EmbreeDevice::check(const std::string& what) const {
  const RTCError code = rtcGetDeviceError(device_);
  if (code == RTC_ERROR_NONE) return;
  std::string message = std::move(pending_error_message());
  pending_error_message().clear();
  if (message.empty()) message = error_name(code);
  throw SolverError(what + ": " + message);
}

// ----- ScanSurface -------------------------------------------------------------------------

void ScanSurface::SceneRelease::operator()(RTCScene scene) const { rtcReleaseScene(scene); }

ScanSurface::ScanSurface(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, SurfaceBuild build) {
  if (V.rows() > 0 && F.rows() == 0) {
    throw InvalidInput(
        "scan surface: the input has no faces; a point cloud cannot be queried, reconstruct a "
        "surface first");
  }
  Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  validate_mesh(mesh, "scan surface");
  check_extent(mesh, "scan surface");
  V_ = std::move(mesh.V);
  T_ = triangulate(F, &face_of_triangle_);

  bounds_ =
      Eigen::AlignedBox3d(V_.colwise().minCoeff().transpose(), V_.colwise().maxCoeff().transpose());
  centre_ = bounds_.center();
  const Eigen::Index n_v = V_.rows(), n_t = T_.rows();

  corners_.resize(9 * static_cast<std::size_t>(n_t));
  spheres_.resize(4 * static_cast<std::size_t>(n_t));
  parallel_for(n_t, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t t = begin; t < end; ++t) {
      for (int k = 0; k < 3; ++k) {
        for (int d = 0; d < 3; ++d) corners_[9 * t + 3 * k + d] = V_(T_(t, k), d);
      }
      const Eigen::Map<const Eigen::Vector3d> a(&corners_[9 * t]), b(&corners_[9 * t + 3]),
          c(&corners_[9 * t + 6]);
      const Eigen::Vector3d centre = (a + b + c) / 3.0;
      const double radius =
          std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(),
                              (c - centre).squaredNorm()}));
      for (int d = 0; d < 3; ++d) spheres_[4 * t + d] = centre[d];
      // Widened by a relative 1e-12 (and the coordinates' rounding) so that rounding never
      // leaves a corner outside.
      spheres_[4 * t + 3] = radius * (1 + 1e-12) + 1e-15 * (centre.cwiseAbs().maxCoeff() + radius);
    }
  });

  device_ = EmbreeDevice::shared();
  const RTCDevice device = device_->handle();
  GeometryPtr geometry(rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE));
  device_->check("scan surface: creating the Embree geometry");

  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), n_v));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n_t));
  device_->check("scan surface: allocating Embree buffers");
  for (Eigen::Index v = 0; v < n_v; ++v) {
    for (int d = 0; d < 3; ++d) vertices[3 * v + d] = static_cast<float>(V_(v, d) - centre_[d]);
  }
  for (Eigen::Index t = 0; t < n_t; ++t) {
    for (int k = 0; k < 3; ++k) indices[3 * t + k] = static_cast<unsigned>(T_(t, k));
  }
  const RTCBuildQuality quality =
      build == SurfaceBuild::few_queries ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH;
  rtcSetGeometryBuildQuality(geometry.get(), quality);
  rtcCommitGeometry(geometry.get());
  device_->check("scan surface: committing the Embree geometry");

  scene_.reset(rtcNewScene(device));
  device_->check("scan surface: creating the Embree scene");
  rtcSetSceneFlags(scene_.get(), RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene_.get(), quality);
  rtcAttachGeometry(scene_.get(), geometry.get());
  rtcCommitScene(scene_.get());
  device_->check("scan surface: building the Embree BVH");
}

void ScanSurface::require_scene(const char* what) const {
  if (!scene_) throw InvalidInput(std::string(what) + ": the surface was moved from");
}

RayHit ScanSurface::cast_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                             double t_min, double t_max) const {
  Eigen::MatrixXd origins = origin.transpose();
  Eigen::MatrixXd directions = direction.transpose();
  const RayHits hits = cast_rays(origins, directions, t_min, t_max);
  RayHit hit;
  hit.hit = hits.hit[0];
  hit.triangle = hits.triangles[0];
  hit.distance = hits.distances[0];
  hit.point = hits.points.row(0).transpose();
  hit.barycentric = hits.barycentric.row(0).transpose();
  hit.normal = hits.normals.row(0).transpose();
  return hit;
}

RayHits ScanSurface::cast_rays(const Eigen::MatrixXd& origins, const Eigen::MatrixXd& directions,
                               double t_min, double t_max) const {
  require_scene("cast_rays");
  require_rows3(origins, "cast_rays: origins");
  require_rows3(directions, "cast_rays: directions");
  if (origins.rows() != directions.rows()) {
    std::ostringstream msg;
    msg << "cast_rays: " << origins.rows() << " origins but " << directions.rows() << " directions";
    throw InvalidInput(msg.str());
  }
  if (!(t_min >= 0) || !(t_max >= t_min)) {
    std::ostringstream msg;
    msg << "cast_rays: need 0 <= t_min <= t_max, got t_min " << t_min << ", t_max " << t_max;
    throw InvalidInput(msg.str());
  }
  const Eigen::Index n = origins.rows();
  for (Eigen::Index r = 0; r < n; ++r) {
    if (!origins.row(r).allFinite()) {
      throw InvalidInput("cast_rays: origin " + std::to_string(r) + " is not finite");
    }
    const double len = directions.row(r).norm();
    if (!(len > 0) || !std::isfinite(len)) {
      throw InvalidInput("cast_rays: direction " + std::to_string(r) + " is zero or not finite");
    }
  }

  RayHits out;
  out.hit.setConstant(n, false);
  out.triangles.setConstant(n, -1);
  out.distances.setConstant(n, kInf);
  out.points.setConstant(n, 3, kNaN);
  out.barycentric.setConstant(n, 2, kNaN);
  out.normals.setConstant(n, 3, kNaN);

  const RTCScene scene = scene_.get();
  parallel_for(n, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (std::ptrdiff_t r = begin; r < end; ++r) {
      const Eigen::Vector3d o = origins.row(r).transpose();
      const Eigen::Vector3d d = directions.row(r).transpose().normalized();
      RTCRayHit ray;
      ray.ray.org_x = static_cast<float>(o.x() - centre_.x());
      ray.ray.org_y = static_cast<float>(o.y() - centre_.y());
      ray.ray.org_z = static_cast<float>(o.z() - centre_.z());
      ray.ray.dir_x = static_cast<float>(d.x());
      ray.ray.dir_y = static_cast<float>(d.y());
      ray.ray.dir_z = static_cast<float>(d.z());
      ray.ray.tnear = static_cast<float>(t_min);
      ray.ray.tfar = static_cast<float>(t_max);
      ray.ray.time = 0.0f;
      ray.ray.mask = ~0u;
      ray.ray.id = 0;
      ray.ray.flags = 0;
      ray.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      ray.hit.primID = RTC_INVALID_GEOMETRY_ID;
      ray.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &ray);
      if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;

      // Refine Embree's single-precision hit on the double triangle (Moller-Trumbore).
      const unsigned prim = ray.hit.primID;
      const double* c = corners_.data() + 9 * static_cast<std::size_t>(prim);
      const Eigen::Map<const Eigen::Vector3d> a(c), b(c + 3), cc(c + 6);
      const Eigen::Vector3d e1 = b - a, e2 = cc - a;
      const Eigen::Vector3d normal = e1.cross(e2);
      double t = ray.ray.tfar, u = ray.hit.u, v = ray.hit.v;
      const Eigen::Vector3d pvec = d.cross(e2);
      const double det = e1.dot(pvec);
      if (std::abs(det) > 1e-12 * e1.norm() * e2.norm()) {
        const Eigen::Vector3d tvec = o - a, qvec = tvec.cross(e1);
        const double t_refined = e2.dot(qvec) / det;
        if (std::isfinite(t_refined)) {
          t = t_refined;
          u = tvec.dot(pvec) / det;
          v = d.dot(qvec) / det;
        }
      }
      u = std::max(u, 0.0);
      v = std::max(v, 0.0);
      if (u + v > 1) {
        const double s = u + v;
        u /= s;
        v /= s;
      }
      out.hit[r] = true;
      out.triangles[r] = static_cast<int>(prim);
      out.distances[r] = t;
      out.points.row(r) = (o + t * d).transpose();
      out.barycentric.row(r) << u, v;
      const double len = normal.norm();
      if (len > 0) out.normals.row(r) = (normal / len).transpose();
    }
  });
  return out;
}

ClosestPoints ScanSurface::closest_points(const Eigen::MatrixXd& queries,
                                          double max_distance) const {
  require_scene("closest_points");
  require_rows3(queries, "closest_points: queries");
  if (!(max_distance >= 0)) {
    std::ostringstream msg;
    msg << "closest_points: max_distance must be >= 0, got " << max_distance;
    throw InvalidInput(msg.str());
  }
  const Eigen::Index n = queries.rows();
  for (Eigen::Index q = 0; q < n; ++q) {
    if (!queries.row(q).allFinite()) {
      throw InvalidInput("closest_points: query " + std::to_string(q) + " is not finite");
    }
  }

  ClosestPoints out;
  out.points.setConstant(n, 3, kNaN);
  out.distances.setConstant(n, kInf);
  out.triangles.setConstant(n, -1);
  out.barycentric.setConstant(n, 2, kNaN);

  // Embree's bounds and query point are single precision around centre_: widen the search
  // radius by their rounding so no triangle is culled that is closer in double precision.
  const double extent = (bounds_.max() - centre_).cwiseAbs().maxCoeff();
  const double max_d2 = max_distance * max_distance;
  const std::vector<std::uint32_t> order = spatial_order(queries);
  // The queries are copied in curve order and the answers kept in that order, then put in
  // place: the search loop reads and writes memory in sequence, and the scattered reads and
  // writes happen in tight loops of independent accesses.
  struct Answer {
    double point[3];
    double u, v;
    double d2;
    int triangle;
  };
  std::vector<double> sorted(3 * static_cast<std::size_t>(n));
  std::vector<Answer> answers(static_cast<std::size_t>(n));
  parallel_for(n, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      const Eigen::Index q = order[static_cast<std::size_t>(i)];
      for (int k = 0; k < 3; ++k) sorted[3 * static_cast<std::size_t>(i) + k] = queries(q, k);
    }
  });
  const RTCScene scene = scene_.get();
  parallel_for(n, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    RTCPointQueryContext context;
    rtcInitPointQueryContext(&context);
    PointQueryState state;
    state.corners = corners_.data();
    state.spheres = spheres_.data();
    int previous = -1;  // closest triangle of the previous query along the curve
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      Answer& answer = answers[static_cast<std::size_t>(i)];
      answer.triangle = -1;
      state.query = Eigen::Map<const Eigen::Vector3d>(&sorted[3 * static_cast<std::size_t>(i)]);
      state.pad = std::ldexp(std::max(extent, (state.query - centre_).cwiseAbs().maxCoeff()), -21);
      state.best_d2 = max_d2;
      state.best_d = kInf;
      state.best = -1;
      float radius = radius_for(max_distance, state.pad);
      if (previous >= 0) {
        // The previous query's triangle bounds this query's distance: start the search there.
        const double* t = corners_.data() + 9 * static_cast<std::size_t>(previous);
        const TrianglePoint guess = closest_on_triangle(
            state.query, Eigen::Map<const Eigen::Vector3d>(t),
            Eigen::Map<const Eigen::Vector3d>(t + 3), Eigen::Map<const Eigen::Vector3d>(t + 6));
        const double d2 = (guess.point - state.query).squaredNorm();
        if (d2 <= max_d2) {
          state.best_d2 = d2;
          state.best_d = std::sqrt(d2);
          state.best = previous;
          state.best_point = guess;
          radius = radius_for(state.best_d, state.pad);
        }
      }
      RTCPointQuery query;
      query.x = static_cast<float>(state.query.x() - centre_.x());
      query.y = static_cast<float>(state.query.y() - centre_.y());
      query.z = static_cast<float>(state.query.z() - centre_.z());
      query.time = 0.0f;
      query.radius = radius;
      rtcPointQuery(scene, &query, &context, &visit_triangle, &state);
      if (state.best < 0) continue;
      previous = state.best;
      for (int k = 0; k < 3; ++k) answer.point[k] = state.best_point.point[k];
      answer.u = state.best_point.u;
      answer.v = state.best_point.v;
      answer.d2 = state.best_d2;
      answer.triangle = state.best;
    }
  });
  parallel_for(n, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      const Answer& answer = answers[static_cast<std::size_t>(i)];
      if (answer.triangle < 0) continue;
      const Eigen::Index q = order[static_cast<std::size_t>(i)];
      for (int k = 0; k < 3; ++k) out.points(q, k) = answer.point[k];
      out.distances[q] = std::sqrt(answer.d2);
      out.triangles[q] = answer.triangle;
      out.barycentric(q, 0) = answer.u;
      out.barycentric(q, 1) = answer.v;
    }
  });
  return out;
}

}  // namespace head_recon
