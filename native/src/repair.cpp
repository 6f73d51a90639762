#include "head_recon/repair.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/scan_surface.h"

namespace head_recon {

namespace {

using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;

// ----- orientation predicates -----------------------------------------------------------

// Six times the signed volume of (a, b, c, d): > 0 if d lies on the side of plane (a, b, c)
// its normal (b - a) x (c - a) points to.
double orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d - a);
}

double orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 u = b - a, v = c - a;
  return u.x() * v.y() - u.y() * v.x();
}

int sign(double x) { return (x > 0) - (x < 0); }

// The coordinates of p other than `axis`.
Vec2 drop_axis(const Vec3& p, int axis) {
  return axis == 0 ? Vec2(p.y(), p.z()) : axis == 1 ? Vec2(p.x(), p.z()) : Vec2(p.x(), p.y());
}

// ----- 2D tests (closed sets) -------------------------------------------------------------

// r lies within the bounding box of segment pq (used once r is known to be on its line).
bool within_box(const Vec2& p, const Vec2& q, const Vec2& r) {
  return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) &&
         std::min(p.y(), q.y()) <= r.y() && r.y() <= std::max(p.y(), q.y());
}

bool segments_meet_2d(const Vec2& p, const Vec2& q, const Vec2& r, const Vec2& s) {
  const int o1 = sign(orient2d(p, q, r)), o2 = sign(orient2d(p, q, s));
  const int o3 = sign(orient2d(r, s, p)), o4 = sign(orient2d(r, s, q));
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  return (o1 == 0 && within_box(p, q, r)) || (o2 == 0 && within_box(p, q, s)) ||
         (o3 == 0 && within_box(r, s, p)) || (o4 == 0 && within_box(r, s, q));
}

// p inside or on a triangle of non-zero area.
bool point_in_triangle_2d(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const int d1 = sign(orient2d(a, b, p)), d2 = sign(orient2d(b, c, p)),
            d3 = sign(orient2d(c, a, p));
  const bool negative = d1 < 0 || d2 < 0 || d3<0, positive = d1> 0 || d2 > 0 || d3 > 0;
  return !(negative && positive);
}

bool segment_meets_triangle_2d(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b,
                               const Vec2& c) {
  if (segments_meet_2d(p, q, a, b) || segments_meet_2d(p, q, b, c) || segments_meet_2d(p, q, c, a))
    return true;
  // Neither endpoint crosses an edge: the segment is inside or outside as a whole.
  return orient2d(a, b, c) != 0 && point_in_triangle_2d(p, a, b, c);
}

bool triangles_meet_2d(const Vec2 (&a)[3], const Vec2 (&b)[3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segments_meet_2d(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3])) return true;
  // No edges cross: one triangle contains the other or they are apart.
  if (orient2d(b[0], b[1], b[2]) != 0 && point_in_triangle_2d(a[0], b[0], b[1], b[2])) return true;
  return orient2d(a[0], a[1], a[2]) != 0 && point_in_triangle_2d(b[0], a[0], a[1], a[2]);
}

// ----- 3D tests ------------------------------------------------------------------------------

// Sets in one plane meet iff their projections meet on all three coordinate planes: at
// least one projection is one-to-one on the plane, and meeting in 3D implies meeting in
// every projection.
bool coplanar_triangles_meet(const Vec3 (&a)[3], const Vec3 (&b)[3]) {
  for (int axis = 0; axis < 3; ++axis) {
    const Vec2 pa[3] = {drop_axis(a[0], axis), drop_axis(a[1], axis), drop_axis(a[2], axis)};
    const Vec2 pb[3] = {drop_axis(b[0], axis), drop_axis(b[1], axis), drop_axis(b[2], axis)};
    if (!triangles_meet_2d(pa, pb)) return false;
  }
  return true;
}

bool segments_meet_3d(const Vec3& p, const Vec3& q, const Vec3& r, const Vec3& s) {
  if (orient3d(p, q, r, s) != 0) return false;
  for (int axis = 0; axis < 3; ++axis)
    if (!segments_meet_2d(drop_axis(p, axis), drop_axis(q, axis), drop_axis(r, axis),
                          drop_axis(s, axis)))
      return false;
  return true;
}

// The longest side of a triangle: its whole point set when the corners are collinear.
void longest_edge(const Vec3 (&t)[3], Vec3& p, Vec3& q) {
  int best = 0;
  double best_length = -1;
  for (int i = 0; i < 3; ++i) {
    const double length = (t[(i + 1) % 3] - t[i]).squaredNorm();
    if (length > best_length) {
      best_length = length;
      best = i;
    }
  }
  p = t[best];
  q = t[(best + 1) % 3];
}

bool is_degenerate(const Vec3 (&t)[3]) { return (t[1] - t[0]).cross(t[2] - t[0]).isZero(0); }

// Closed segment pq against a closed triangle t of any shape.
bool segment_meets_triangle(const Vec3& p, const Vec3& q, const Vec3 (&t)[3]) {
  if (is_degenerate(t)) {
    Vec3 r, s;
    longest_edge(t, r, s);
    return segments_meet_3d(p, q, r, s);
  }
  const int sp = sign(orient3d(t[0], t[1], t[2], p)), sq = sign(orient3d(t[0], t[1], t[2], q));
  if (sp * sq > 0) return false;
  if (sp == 0 && sq == 0) {
    for (int axis = 0; axis < 3; ++axis)
      if (!segment_meets_triangle_2d(drop_axis(p, axis), drop_axis(q, axis), drop_axis(t[0], axis),
                                     drop_axis(t[1], axis), drop_axis(t[2], axis)))
        return false;
    return true;
  }
  // The endpoints are on both sides of (or on) the plane: the segment meets the triangle iff
  // its line passes every edge on the same side.
  const int s0 = sign(orient3d(p, q, t[0], t[1])), s1 = sign(orient3d(p, q, t[1], t[2])),
            s2 = sign(orient3d(p, q, t[2], t[0]));
  const bool negative = s0 < 0 || s1 < 0 || s2<0, positive = s0> 0 || s1 > 0 || s2 > 0;
  return !(negative && positive);
}

// Extent along `line` of the points where triangle t meets a plane, given the corners'
// orientations d against that plane (not all of one sign, not all zero).
void chord_interval(const Vec3 (&t)[3], const double (&d)[3], const Vec3& line, double& lo,
                    double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  auto add = [&](double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  };
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) add(line.dot(t[i]));
    const int j = (i + 1) % 3;
    if ((d[i] > 0 && d[j] < 0) || (d[i] < 0 && d[j] > 0)) {
      const double s = d[i] / (d[i] - d[j]);
      add(line.dot(t[i] + s * (t[j] - t[i])));
    }
  }
}

bool triangles_meet(const Vec3 (&a)[3], const Vec3 (&b)[3]) {
  const bool flat_a = is_degenerate(a), flat_b = is_degenerate(b);
  if (flat_a || flat_b) {
    Vec3 p, q;
    if (flat_a && flat_b) {
      Vec3 r, s;
      longest_edge(a, p, q);
      longest_edge(b, r, s);
      return segments_meet_3d(p, q, r, s);
    }
    longest_edge(flat_a ? a : b, p, q);
    return segment_meets_triangle(p, q, flat_a ? b : a);
  }
  double db[3], da[3];
  for (int i = 0; i < 3; ++i) db[i] = orient3d(a[0], a[1], a[2], b[i]);
  if ((db[0] > 0 && db[1] > 0 && db[2] > 0) || (db[0] < 0 && db[1] < 0 && db[2] < 0)) return false;
  for (int i = 0; i < 3; ++i) da[i] = orient3d(b[0], b[1], b[2], a[i]);
  if ((da[0] > 0 && da[1] > 0 && da[2] > 0) || (da[0] < 0 && da[1] < 0 && da[2] < 0)) return false;
  const bool coplanar_b = db[0] == 0 && db[1] == 0 && db[2] == 0;
  const bool coplanar_a = da[0] == 0 && da[1] == 0 && da[2] == 0;
  const Vec3 line = (a[1] - a[0]).cross(a[2] - a[0]).cross((b[1] - b[0]).cross(b[2] - b[0]));
  if (coplanar_a || coplanar_b || line.isZero(0)) return coplanar_triangles_meet(a, b);
  // Both triangles cross the line where the planes meet; they meet iff their chords overlap.
  double a_lo, a_hi, b_lo, b_hi;
  chord_interval(a, da, line, a_lo, a_hi);
  chord_interval(b, db, line, b_lo, b_hi);
  return std::max(a_lo, b_lo) <= std::min(a_hi, b_hi);
}

// ----- self-intersection search ----------------------------------------------------------

struct GeometryRelease {
  void operator()(RTCGeometry geometry) const { rtcReleaseGeometry(geometry); }
};
struct SceneRelease {
  void operator()(RTCScene scene) const { rtcReleaseScene(scene); }
};
using GeometryPtr = std::unique_ptr<RTCGeometryTy, GeometryRelease>;
using ScenePtr = std::unique_ptr<RTCSceneTy, SceneRelease>;

// A mesh triangulated once, with the triangles of each face.
struct Triangulation {
  Eigen::MatrixXi T;
  Eigen::VectorXi face_of_triangle;
  std::vector<int> first;  // triangles of face f: first[f] .. first[f + 1] - 1

  explicit Triangulation(const Eigen::MatrixXi& F) {
    T = triangulate(F, &face_of_triangle);
    first.assign(static_cast<std::size_t>(F.rows()) + 1, 0);
    for (Eigen::Index t = 0; t < T.rows(); ++t) ++first[face_of_triangle[t] + 1];
    for (std::size_t f = 1; f < first.size(); ++f) first[f] += first[f - 1];
  }
};

struct CollideState {
  const Eigen::MatrixXd* V;
  const Triangulation* mesh;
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
  if (shared == 0) return triangles_meet(a, b);
  // One shared corner p: they meet beyond p iff the side opposite p of one meets the other.
  return segment_meets_triangle(a[(shared_s + 1) % 3], a[(shared_s + 2) % 3], b) ||
         segment_meets_triangle(b[(shared_t + 1) % 3], b[(shared_t + 2) % 3], a);
}

// Faces f and g (f != g) meet under the neighbour rule in shape V.
bool faces_meet(const Eigen::MatrixXd& V, const Triangulation& mesh, int f, int g) {
  for (int s = mesh.first[f]; s < mesh.first[f + 1]; ++s)
    for (int t = mesh.first[g]; t < mesh.first[g + 1]; ++t)
      if (mesh_triangles_meet(V, mesh.T, s, t)) return true;
  return false;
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

// The triangles of T whose bounding boxes meet the bounding box of the triangles `subset`:
// the only ones that can meet a triangle of the subset.
std::vector<int> triangles_near(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                const std::vector<int>& subset) {
  Eigen::RowVector3d lo = V.row(T(subset.front(), 0)), hi = lo;
  for (int t : subset)
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(V.row(T(t, k)));
      hi = hi.cwiseMax(V.row(T(t, k)));
    }
  std::vector<int> near;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    bool outside = false;
    for (int axis = 0; axis < 3 && !outside; ++axis) {
      const double a = V(T(t, 0), axis), b = V(T(t, 1), axis), c = V(T(t, 2), axis);
      outside = std::max({a, b, c}) < lo[axis] || std::min({a, b, c}) > hi[axis];
    }
    if (!outside) near.push_back(static_cast<int>(t));
  }
  return near;
}

// Self-intersecting face pairs with at least one triangle in `subset` (every pair when
// subset is null), sorted and unique.
std::vector<std::pair<int, int>> collide(const Eigen::MatrixXd& V, const Triangulation& mesh,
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

std::vector<std::pair<int, int>> find_self_intersections(const Eigen::MatrixXd& V,
                                                         const Eigen::MatrixXi& F) {
  const Triangulation mesh(F);
  return collide(V, mesh, nullptr);
}

void validate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& what) {
  Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  validate_mesh(mesh, what);
}

void validate_pair(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                   const Eigen::MatrixXi& F, const std::string& what) {
  validate(V, F, what);
  if (V_reference.rows() != V.rows() || V_reference.cols() != 3) {
    std::ostringstream msg;
    msg << what << ": V_reference must be " << V.rows() << " by 3 like V, got "
        << V_reference.rows() << " by " << V_reference.cols();
    throw InvalidInput(msg.str());
  }
  validate(V_reference, F, what + " (V_reference)");
}

// Sum of the cross products of a face's triangles: twice its area along its normal.
Vec3 face_area_vector(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::Index f) {
  const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  if (face_size(F, f) == 3) return (b - a).cross(c - a);
  const Vec3 d = V.row(F(f, 3));
  return (c - a).cross(d - b);
}

Eigen::VectorXi ids_of(const std::vector<char>& flags) {
  Eigen::Index count = std::count(flags.begin(), flags.end(), char{1});
  Eigen::VectorXi ids(count);
  Eigen::Index k = 0;
  for (std::size_t f = 0; f < flags.size(); ++f)
    if (flags[f]) ids[k++] = static_cast<int>(f);
  return ids;
}

bool face_flipped(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                  const Eigen::MatrixXi& F, Eigen::Index f, double min_cos) {
  const Vec3 n = face_area_vector(V, F, f), r = face_area_vector(V_reference, F, f);
  const double length = n.norm() * r.norm();
  return length > 0 && n.dot(r) < min_cos * length;
}

// A face's area; `thin` tells whether a corner angle is below min_angle.
double face_area_and_angle(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::Index f,
                           double min_angle, bool& thin) {
  thin = false;
  const int n = face_size(F, f);
  for (int k = 0; k < n; ++k) {
    const Vec3 p = V.row(F(f, k));
    const Vec3 e1 = Vec3(V.row(F(f, (k + 1) % n))) - p;
    const Vec3 e2 = Vec3(V.row(F(f, (k + n - 1) % n))) - p;
    const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    if (!(angle >= min_angle)) thin = true;
  }
  return 0.5 * face_area_vector(V, F, f).norm();
}

bool too_small(double area, double threshold) { return !(area >= threshold) || area == 0; }

Eigen::VectorXi find_flipped(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                             const Eigen::MatrixXi& F, double min_cos) {
  std::vector<char> flipped(static_cast<std::size_t>(F.rows()), 0);
  parallel_for(F.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t f = begin; f < end; ++f)
      flipped[f] = face_flipped(V, V_reference, F, f, min_cos);
  });
  return ids_of(flipped);
}

Eigen::VectorXi find_degenerate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                double min_area_ratio, double min_angle) {
  const Eigen::Index n_faces = F.rows();
  if (n_faces == 0) return Eigen::VectorXi(0);
  Eigen::VectorXd area(n_faces);
  std::vector<char> degenerate(static_cast<std::size_t>(n_faces), 0);
  parallel_for(n_faces, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t f = begin; f < end; ++f) {
      bool thin = false;
      area[f] = face_area_and_angle(V, F, f, min_angle, thin);
      degenerate[f] = thin;
    }
  });
  const double threshold = min_area_ratio * area.mean();
  for (Eigen::Index f = 0; f < n_faces; ++f)
    if (too_small(area[f], threshold)) degenerate[f] = 1;
  return ids_of(degenerate);
}

// ----- repair ------------------------------------------------------------------------------

constexpr double kMinAreaRatio = 1e-6;
constexpr double kMinAngle = 1e-4;

// The defects of a shape being repaired, kept face by face so that a round re-examines only
// the faces whose corners moved.
class DefectTracker {
 public:
  DefectTracker(const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F,
                const Triangulation& mesh, const Eigen::VectorXi& locked)
      : reference_(V_reference),
        F_(F),
        mesh_(mesh),
        free_(static_cast<std::size_t>(F.rows()), 1),
        flipped_(static_cast<std::size_t>(F.rows()), 0),
        thin_(static_cast<std::size_t>(F.rows()), 0),
        area_(F.rows()) {
    if (locked.size() == 0) return;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      bool free = false;
      for (int k = 0; k < face_size(F, f) && !free; ++k) free = locked[F(f, k)] == 0;
      free_[static_cast<std::size_t>(f)] = free;
    }
  }

  // Examines every face of V; `known`, when given, are V's self-intersecting pairs.
  void detect_all(const Eigen::MatrixXd& V, const std::vector<std::pair<int, int>>* known) {
    pairs_ = known ? *known : collide(V, mesh_, nullptr);
    parallel_for(F_.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
      for (std::ptrdiff_t f = begin; f < end; ++f) examine(V, static_cast<int>(f));
    });
  }

  // Re-examines the faces `changed` (ascending, unique) of V; the others are as before.
  void update(const Eigen::MatrixXd& V, const std::vector<int>& changed) {
    std::vector<char> is_changed(static_cast<std::size_t>(F_.rows()), 0);
    std::vector<int> triangles;
    for (int f : changed) {
      is_changed[f] = 1;
      for (int t = mesh_.first[f]; t < mesh_.first[f + 1]; ++t) triangles.push_back(t);
    }
    parallel_for(static_cast<std::ptrdiff_t>(changed.size()),
                 [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                   for (std::ptrdiff_t i = begin; i < end; ++i) examine(V, changed[i]);
                 });
    std::vector<std::pair<int, int>> pairs = collide(V, mesh_, &triangles);
    for (const auto& pair : pairs_)
      if (!is_changed[pair.first] && !is_changed[pair.second]) pairs.push_back(pair);
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    pairs_.swap(pairs);
  }

  Eigen::Index intersections() const { return static_cast<Eigen::Index>(pairs_.size()); }
  const std::vector<std::pair<int, int>>& pairs() const { return pairs_; }
  Eigen::Index flipped() const {
    return static_cast<Eigen::Index>(std::count(flipped_.begin(), flipped_.end(), char{1}));
  }
  Eigen::Index degenerate() const {
    const std::vector<char> flags = degenerate_flags();
    return static_cast<Eigen::Index>(std::count(flags.begin(), flags.end(), char{1}));
  }

  // The faces to untangle, ascending: defects of V that the reference does not share and
  // that moving a free vertex can reach (a face, or for a pair either face, has a corner
  // that is not locked).
  std::vector<int> offending() {
    std::vector<char> bad = flipped_;
    for (const auto& pair : pairs_)
      if ((free_[pair.first] || free_[pair.second]) &&
          !faces_meet(reference_, mesh_, pair.first, pair.second)) {
        bad[pair.first] = 1;
        bad[pair.second] = 1;
      }
    const std::vector<char> degenerate = degenerate_flags();
    if (std::find(degenerate.begin(), degenerate.end(), char{1}) != degenerate.end()) {
      if (!reference_degenerate_found_) {
        const Eigen::VectorXi ids = find_degenerate(reference_, F_, kMinAreaRatio, kMinAngle);
        reference_degenerate_.assign(static_cast<std::size_t>(F_.rows()), 0);
        for (Eigen::Index k = 0; k < ids.size(); ++k) reference_degenerate_[ids[k]] = 1;
        reference_degenerate_found_ = true;
      }
      for (std::size_t f = 0; f < degenerate.size(); ++f)
        if (degenerate[f] && !reference_degenerate_[f]) bad[f] = 1;
    }
    // A face with only locked corners still offends as part of a pair whose other face can
    // move; it seeds the region around it, so the free neighbours make room.
    std::vector<char> reachable = free_;
    for (const auto& pair : pairs_) {
      if (bad[pair.second] && free_[pair.second]) reachable[pair.first] = 1;
      if (bad[pair.first] && free_[pair.first]) reachable[pair.second] = 1;
    }
    std::vector<int> faces;
    for (std::size_t f = 0; f < bad.size(); ++f)
      if (bad[f] && reachable[f]) faces.push_back(static_cast<int>(f));
    return faces;
  }

 private:
  void examine(const Eigen::MatrixXd& V, int f) {
    bool thin = false;
    area_[f] = face_area_and_angle(V, F_, f, kMinAngle, thin);
    thin_[f] = thin;
    flipped_[f] = face_flipped(V, reference_, F_, f, 0.0);
  }

  std::vector<char> degenerate_flags() const {
    std::vector<char> flags = thin_;
    if (area_.size() == 0) return flags;
    const double threshold = kMinAreaRatio * area_.mean();
    for (Eigen::Index f = 0; f < area_.size(); ++f)
      if (too_small(area_[f], threshold)) flags[static_cast<std::size_t>(f)] = 1;
    return flags;
  }

  const Eigen::MatrixXd& reference_;
  const Eigen::MatrixXi& F_;
  const Triangulation& mesh_;
  std::vector<char> free_;  // per face: a corner is not locked
  std::vector<std::pair<int, int>> pairs_;
  std::vector<char> flipped_, thin_;
  Eigen::VectorXd area_;
  std::vector<char> reference_degenerate_;
  bool reference_degenerate_found_ = false;
};

std::vector<std::vector<int>> vertex_neighbours(const Eigen::MatrixXi& F, Eigen::Index n_vertices) {
  std::vector<std::vector<int>> neighbours(static_cast<std::size_t>(n_vertices));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
  }
  for (auto& list : neighbours) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return neighbours;
}

std::vector<std::vector<int>> vertex_faces(const Eigen::MatrixXi& F, Eigen::Index n_vertices) {
  std::vector<std::vector<int>> faces(static_cast<std::size_t>(n_vertices));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k) faces[F(f, k)].push_back(static_cast<int>(f));
  return faces;
}

// Adds to `region` the free vertices within `rings` edges of `seeds` (seeds included).
// Locked vertices are passed through but never added.
void add_rings(const std::vector<int>& seeds, int rings,
               const std::vector<std::vector<int>>& neighbours, const Eigen::VectorXi& locked,
               std::vector<char>& region) {
  std::vector<int> distance(region.size(), -1), frontier;
  for (int v : seeds)
    if (distance[v] < 0) {
      distance[v] = 0;
      frontier.push_back(v);
    }
  std::vector<int> reached = frontier;
  for (int ring = 0; ring < rings; ++ring) {
    std::vector<int> next;
    for (int v : frontier)
      for (int u : neighbours[v])
        if (distance[u] < 0) {
          distance[u] = ring + 1;
          next.push_back(u);
        }
    reached.insert(reached.end(), next.begin(), next.end());
    frontier.swap(next);
  }
  for (int v : reached)
    if (!(locked.size() > 0 && locked[v] == 1)) region[v] = 1;
}

// Smooth displacement of the region: minimises the squared uniform Laplacian of D at every
// vertex whose Laplacian involves a region vertex, the vertices outside the region fixed at
// D. The fixed vertices give boundary values and slopes, so a displacement the fixed
// vertices carry (a fitted lip contour that may not move) continues smoothly into the
// region instead of ending in a spike. A tiny pull towards zero displacement (the
// reference) keeps the system definite for a region without fixed neighbours.
Eigen::MatrixXd smooth_displacement(const std::vector<int>& members,
                                    const std::vector<char>& region,
                                    const std::vector<std::vector<int>>& neighbours,
                                    const Eigen::MatrixXd& D) {
  const Eigen::Index n = static_cast<Eigen::Index>(members.size());
  std::vector<int> column(region.size(), -1), row(region.size(), -1), rows;
  for (Eigen::Index i = 0; i < n; ++i) column[members[i]] = static_cast<int>(i);
  auto add_row = [&](int v) {
    if (row[v] < 0) {
      row[v] = static_cast<int>(rows.size());
      rows.push_back(v);
    }
  };
  for (int v : members) {
    add_row(v);
    for (int u : neighbours[v]) add_row(u);
  }
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size());
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::MatrixXd known = Eigen::MatrixXd::Zero(m, 3);
  for (Eigen::Index r = 0; r < m; ++r) {
    const int w = rows[r];
    const double degree = static_cast<double>(neighbours[w].size());
    if (column[w] >= 0)
      entries.emplace_back(r, column[w], -degree);
    else
      known.row(r) -= degree * D.row(w);
    for (int u : neighbours[w]) {
      if (column[u] >= 0)
        entries.emplace_back(r, column[u], 1.0);
      else
        known.row(r) += D.row(u);
    }
  }
  Eigen::SparseMatrix<double> L(m, n);
  L.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseMatrix<double> identity(n, n);
  identity.setIdentity();
  const Eigen::SparseMatrix<double> A =
      Eigen::SparseMatrix<double>(L.transpose() * L) + 1e-6 * identity;
  const Eigen::MatrixXd rhs = -(L.transpose() * known);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success)
    throw SolverError("repair: factorising the region's bi-Laplacian failed");
  Eigen::MatrixXd H = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !H.allFinite())
    throw SolverError("repair: solving for the region's smooth displacement failed");
  return H;
}

}  // namespace

bool triangles_intersect(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2, const Eigen::Vector3d& b0,
                         const Eigen::Vector3d& b1, const Eigen::Vector3d& b2) {
  const Vec3 a[3] = {a0, a1, a2}, b[3] = {b0, b1, b2};
  return triangles_meet(a, b);
}

std::vector<std::pair<int, int>> self_intersections(const Eigen::MatrixXd& V,
                                                    const Eigen::MatrixXi& F) {
  validate(V, F, "self_intersections");
  return find_self_intersections(V, F);
}

Eigen::VectorXi flipped_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                              const Eigen::MatrixXi& F, double min_cos) {
  validate_pair(V, V_reference, F, "flipped_faces");
  if (!(min_cos >= -1.0 && min_cos <= 1.0))
    throw InvalidInput("flipped_faces: min_cos must be in [-1, 1], got " + std::to_string(min_cos));
  return find_flipped(V, V_reference, F, min_cos);
}

Eigen::VectorXi degenerate_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 double min_area_ratio, double min_angle) {
  validate(V, F, "degenerate_faces");
  if (!(min_area_ratio >= 0) || !std::isfinite(min_area_ratio))
    throw InvalidInput("degenerate_faces: min_area_ratio must be finite and >= 0, got " +
                       std::to_string(min_area_ratio));
  if (!(min_angle >= 0) || !std::isfinite(min_angle))
    throw InvalidInput("degenerate_faces: min_angle must be finite and >= 0, got " +
                       std::to_string(min_angle));
  return find_degenerate(V, F, min_area_ratio, min_angle);
}

RepairResult repair(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                    const Eigen::MatrixXi& F, const RepairOptions& options) {
  validate_pair(V, V_reference, F, "repair");
  if (options.max_iterations < 0)
    throw InvalidInput("repair: max_iterations must be >= 0, got " +
                       std::to_string(options.max_iterations));
  if (options.rings < 0)
    throw InvalidInput("repair: rings must be >= 0, got " + std::to_string(options.rings));
  if (!(options.step > 0 && options.step <= 1))
    throw InvalidInput("repair: step must be in (0, 1], got " + std::to_string(options.step));
  const Eigen::VectorXi& locked = options.locked;
  if (locked.size() != 0) {
    if (locked.size() != V.rows()) {
      std::ostringstream msg;
      msg << "repair: locked must be empty or have " << V.rows() << " entries, got "
          << locked.size();
      throw InvalidInput(msg.str());
    }
    for (Eigen::Index v = 0; v < locked.size(); ++v)
      if (locked[v] != 0 && locked[v] != 1) {
        std::ostringstream msg;
        msg << "repair: locked must hold 0 or 1, entry " << v << " is " << locked[v];
        throw InvalidInput(msg.str());
      }
  }

  RepairResult result;
  result.V = V;
  const Triangulation mesh(F);
  DefectTracker defects(V_reference, F, mesh, locked);
  defects.detect_all(V, options.intersections ? &*options.intersections : nullptr);
  result.intersections_before = defects.intersections();
  result.flipped_before = defects.flipped();
  result.degenerate_before = defects.degenerate();
  std::vector<int> offending = defects.offending();

  if (!offending.empty() && options.max_iterations > 0) {
    const std::vector<std::vector<int>> neighbours = vertex_neighbours(F, V.rows());
    const std::vector<std::vector<int>> faces_of = vertex_faces(F, V.rows());
    Eigen::MatrixXd D = V - V_reference;
    std::vector<char> region(static_cast<std::size_t>(V.rows()), 0);
    std::vector<int> members;
    Eigen::MatrixXd H;
    Eigen::Index previous = std::numeric_limits<Eigen::Index>::max();

    for (int iteration = 1; iteration <= options.max_iterations && !offending.empty();
         ++iteration) {
      const Eigen::Index targets = static_cast<Eigen::Index>(offending.size());
      std::vector<char> grown = region;
      if (targets >= previous) add_rings(members, 1, neighbours, locked, grown);
      previous = targets;
      std::vector<int> seeds;
      for (int f : offending)
        for (int k = 0; k < face_size(F, f); ++k) seeds.push_back(F(f, k));
      add_rings(seeds, options.rings, neighbours, locked, grown);

      if (grown != region || members.empty()) {
        region.swap(grown);
        members.clear();
        for (std::size_t v = 0; v < region.size(); ++v)
          if (region[v]) members.push_back(static_cast<int>(v));
        if (members.empty()) break;  // every vertex that could help is locked
        H = smooth_displacement(members, region, neighbours, D);
      }

      std::vector<int> changed;
      for (std::size_t i = 0; i < members.size(); ++i) {
        const int v = members[i];
        D.row(v) += options.step * (H.row(static_cast<Eigen::Index>(i)) - D.row(v));
        const Eigen::RowVector3d moved = V_reference.row(v) + D.row(v);
        if (moved == result.V.row(v)) continue;
        result.V.row(v) = moved;
        changed.insert(changed.end(), faces_of[v].begin(), faces_of[v].end());
      }
      std::sort(changed.begin(), changed.end());
      changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
      result.iterations = iteration;
      defects.update(result.V, changed);
      offending = defects.offending();
    }
  }

  result.intersections_after = defects.intersections();
  result.intersecting_pairs = defects.pairs();
  result.flipped_after = defects.flipped();
  result.degenerate_after = defects.degenerate();
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (result.V.row(v) != V.row(v)) ++result.moved_vertices;
  return result;
}

}  // namespace head_recon
