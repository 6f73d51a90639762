#include "head_recon/self_intersections.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>

#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/scan_surface.h"
#include "head_recon/triangle_intersection.h"

namespace head_recon {

namespace {

using Vec3 = Eigen::Vector3d;

struct GeometryRelease {
  void operator()(RTCGeometry geometry) const { rtcReleaseGeometry(geometry); }
};
struct SceneRelease {
  void operator()(RTCScene scene) const { rtcReleaseScene(scene); }
};
using GeometryPtr = std::unique_ptr<RTCGeometryTy, GeometryRelease>;
using ScenePtr = std::unique_ptr<RTCSceneTy, SceneRelease>;

struct CollideState {
  const Eigen::MatrixXd* V;
  const FaceTriangulation* mesh;
  const std::vector<int>* subset;      // scene 0's primitive i is triangle (*subset)[i]
  const std::vector<int>* candidates;  // scene 1's primitive i is triangle (*candidates)[i]
  std::mutex mutex;
  std::vector<std::pair<int, int>> pairs;  // face ids, f < g (duplicates possible)
  std::exception_ptr error;
};

// The geometry's user pointer is its boxes: 6 floats per primitive, lower xyz, upper xyz.
void triangle_bounds(const RTCBoundsFunctionArguments* args) {
  const float* b =
      static_cast<const float*>(args->geometryUserPtr) + 6 * static_cast<std::size_t>(args->primID);
  RTCBounds* out = args->bounds_o;
  out->lower_x = b[0];
  out->lower_y = b[1];
  out->lower_z = b[2];
  out->upper_x = b[3];
  out->upper_y = b[4];
  out->upper_z = b[5];
}

void corners(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, int t, Vec3 (&out)[3]) {
  for (int k = 0; k < 3; ++k) out[k] = V.row(T(t, k)).transpose();
}

// The neighbour rule of self_intersections for triangles s and t of one mesh.
bool mesh_triangles_meet(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, int s, int t) {
  int shared = 0, shared_s = -1, shared_t = -1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (T(s, i) == T(t, j)) {
        ++shared;
        shared_s = i;
        shared_t = j;
      }
  if (shared >= 2) return false;
  Vec3 a[3], b[3];
  corners(V, T, s, a);
  corners(V, T, t, b);
  if (shared == 0) return triangles_intersect(a[0], a[1], a[2], b[0], b[1], b[2]);
  // One shared corner p: they meet beyond p iff the side opposite p of one meets the other.
  return segment_intersects_triangle(a[(shared_s + 1) % 3], a[(shared_s + 2) % 3], b[0], b[1],
                                     b[2]) ||
         segment_intersects_triangle(b[(shared_t + 1) % 3], b[(shared_t + 2) % 3], a[0], a[1],
                                     a[2]);
}

void collide_pairs(void* user, RTCCollision* collisions, unsigned int count) {
  auto* state = static_cast<CollideState*>(user);
  try {
    const Eigen::VectorXi& face_of_triangle = state->mesh->face_of_triangle;
    std::vector<std::pair<int, int>> found;
    for (unsigned int c = 0; c < count; ++c) {
      int s = static_cast<int>(collisions[c].primID0);
      if (state->subset) s = (*state->subset)[static_cast<std::size_t>(s)];
      int t = static_cast<int>(collisions[c].primID1);
      if (state->candidates) t = (*state->candidates)[static_cast<std::size_t>(t)];
      if (s == t) continue;
      const int f = face_of_triangle[s], g = face_of_triangle[t];
      if (f == g) continue;
      if (mesh_triangles_meet(*state->V, state->mesh->T, s, t))
        found.emplace_back(std::min(f, g), std::max(f, g));
    }
    if (found.empty()) return;
    std::lock_guard<std::mutex> lock(state->mutex);
    state->pairs.insert(state->pairs.end(), found.begin(), found.end());
  } catch (...) {
    std::lock_guard<std::mutex> lock(state->mutex);
    if (!state->error) state->error = std::current_exception();
  }
}

// Boxes of the triangles `ids` of T (all triangles when ids is null), in single precision
// relative to `centre`, each rounded outwards so it still holds the double-precision
// triangle.
std::vector<float> triangle_boxes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                  const std::vector<int>* ids, const Eigen::RowVector3d& centre) {
  const std::ptrdiff_t count =
      ids ? static_cast<std::ptrdiff_t>(ids->size()) : static_cast<std::ptrdiff_t>(T.rows());
  std::vector<float> bounds(6 * static_cast<std::size_t>(count));
  constexpr float kInf = std::numeric_limits<float>::infinity();
  parallel_for(count, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i) {
      const int t = ids ? (*ids)[static_cast<std::size_t>(i)] : static_cast<int>(i);
      Eigen::RowVector3d lo = V.row(T(t, 0)) - centre, hi = lo;
      for (int k = 1; k < 3; ++k) {
        lo = lo.cwiseMin(V.row(T(t, k)) - centre);
        hi = hi.cwiseMax(V.row(T(t, k)) - centre);
      }
      float* b = bounds.data() + 6 * i;
      for (int k = 0; k < 3; ++k) {
        b[k] = std::nextafter(static_cast<float>(lo[k]), -kInf);
        b[3 + k] = std::nextafter(static_cast<float>(hi[k]), kInf);
      }
    }
  });
  return bounds;
}

// A BVH scene of user boxes (`bounds` must outlive it), built at the given quality.
ScenePtr box_scene(const EmbreeDevice& device, std::vector<float>& bounds,
                   RTCBuildQuality quality) {
  GeometryPtr geometry(rtcNewGeometry(device.handle(), RTC_GEOMETRY_TYPE_USER));
  device.check("self_intersections: creating the Embree geometry");
  rtcSetGeometryUserPrimitiveCount(geometry.get(), static_cast<unsigned>(bounds.size() / 6));
  rtcSetGeometryUserData(geometry.get(), bounds.data());
  rtcSetGeometryBoundsFunction(geometry.get(), &triangle_bounds, nullptr);
  rtcSetGeometryBuildQuality(geometry.get(), quality);
  rtcCommitGeometry(geometry.get());
  device.check("self_intersections: committing the Embree geometry");
  ScenePtr scene(rtcNewScene(device.handle()));
  device.check("self_intersections: creating the Embree scene");
  rtcSetSceneBuildQuality(scene.get(), quality);
  rtcAttachGeometry(scene.get(), geometry.get());
  rtcCommitScene(scene.get());
  device.check("self_intersections: building the Embree BVH");
  return scene;
}

// The triangles of T whose bounding boxes meet the bounding box of a triangle of `subset`:
// the only ones that can meet a triangle of the subset. The subset's boxes mark the cells of
// a uniform grid they overlap (a moved region often lies in several places, the two sides of
// the jaw and the eyes, and one box around all of it would hold the whole head), and a
// triangle is kept when its box overlaps a marked cell: two boxes that meet share a point,
// and with it that point's cell.
std::vector<int> triangles_near(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                const std::vector<int>& subset) {
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  constexpr int kCells = 64;  // along the longest side of V's bounding box
  const double cell = std::max((hi - lo).maxCoeff() / kCells, std::numeric_limits<double>::min());
  auto cell_range = [&](int t, Eigen::Array3i& from, Eigen::Array3i& to) {
    for (int axis = 0; axis < 3; ++axis) {
      const double a = V(T(t, 0), axis), b = V(T(t, 1), axis), c = V(T(t, 2), axis);
      from[axis] = std::clamp(static_cast<int>(std::floor((std::min({a, b, c}) - lo[axis]) / cell)), 0, kCells);
      to[axis] = std::clamp(static_cast<int>(std::floor((std::max({a, b, c}) - lo[axis]) / cell)), 0, kCells);
    }
  };
  constexpr int kSide = kCells + 1;
  std::vector<char> marked(static_cast<std::size_t>(kSide) * kSide * kSide, 0);
  Eigen::Array3i from, to;
  for (int t : subset) {
    cell_range(t, from, to);
    for (int x = from[0]; x <= to[0]; ++x)
      for (int y = from[1]; y <= to[1]; ++y)
        for (int z = from[2]; z <= to[2]; ++z) marked[(static_cast<std::size_t>(x) * kSide + y) * kSide + z] = 1;
  }
  std::vector<int> near;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    cell_range(static_cast<int>(t), from, to);
    bool meets = false;
    for (int x = from[0]; x <= to[0] && !meets; ++x)
      for (int y = from[1]; y <= to[1] && !meets; ++y)
        for (int z = from[2]; z <= to[2] && !meets; ++z)
          meets = marked[(static_cast<std::size_t>(x) * kSide + y) * kSide + z] != 0;
    if (meets) near.push_back(static_cast<int>(t));
  }
  return near;
}

}  // namespace

FaceTriangulation::FaceTriangulation(const Eigen::MatrixXi& F) {
  T = triangulate(F, &face_of_triangle);
  first.assign(static_cast<std::size_t>(F.rows()) + 1, 0);
  for (Eigen::Index t = 0; t < T.rows(); ++t) ++first[face_of_triangle[t] + 1];
  for (std::size_t f = 1; f < first.size(); ++f) first[f] += first[f - 1];
}

std::vector<std::pair<int, int>> self_intersecting_pairs(const Eigen::MatrixXd& V,
                                                         const FaceTriangulation& mesh,
                                                         const std::vector<int>* subset) {
  if (mesh.T.rows() < 2 || (subset && subset->empty())) return {};
  const Eigen::RowVector3d centre = 0.5 * (V.colwise().minCoeff() + V.colwise().maxCoeff());
  const std::vector<int> near = subset ? triangles_near(V, mesh.T, *subset) : std::vector<int>{};
  const std::vector<int>* candidates = subset ? &near : nullptr;
  std::vector<float> others = triangle_boxes(V, mesh.T, candidates, centre);
  std::vector<float> part =
      subset ? triangle_boxes(V, mesh.T, subset, centre) : std::vector<float>{};

  CollideState state;
  state.V = &V;
  state.mesh = &mesh;
  state.subset = subset;
  state.candidates = candidates;
  const std::shared_ptr<EmbreeDevice> device = EmbreeDevice::shared();
  // The whole mesh's BVH is built once per repair at Embree's default quality; the small
  // BVHs of each round's moved triangles and their surroundings are built with the fast
  // low-quality builder, which costs less than the collision time it gives away.
  const RTCBuildQuality quality = subset ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_MEDIUM;
  const ScenePtr others_scene = box_scene(*device, others, quality);
  const ScenePtr part_scene = subset ? box_scene(*device, part, quality) : nullptr;
  rtcCollide(subset ? part_scene.get() : others_scene.get(), others_scene.get(), &collide_pairs,
             &state);
  device->check("self_intersections: Embree collision");
  if (state.error) std::rethrow_exception(state.error);

  std::vector<std::pair<int, int>>& pairs = state.pairs;
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return std::move(pairs);
}

bool faces_intersect(const Eigen::MatrixXd& V, const FaceTriangulation& mesh, int f, int g) {
  for (int s = mesh.first[f]; s < mesh.first[f + 1]; ++s)
    for (int t = mesh.first[g]; t < mesh.first[g + 1]; ++t)
      if (mesh_triangles_meet(V, mesh.T, s, t)) return true;
  return false;
}

std::vector<std::pair<int, int>> self_intersections(const Eigen::MatrixXd& V,
                                                    const Eigen::MatrixXi& F) {
  Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  validate_mesh(mesh, "self_intersections");
  return self_intersecting_pairs(V, FaceTriangulation(F), nullptr);
}

}  // namespace head_recon
