#include "head_recon/triangle_intersection.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>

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
}  // namespace

bool triangles_intersect(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2, const Eigen::Vector3d& b0,
                         const Eigen::Vector3d& b1, const Eigen::Vector3d& b2) {
  const Vec3 a[3] = {a0, a1, a2}, b[3] = {b0, b1, b2};
  return triangles_meet(a, b);
}

bool segment_intersects_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                 const Eigen::Vector3d& a2) {
  const Vec3 a[3] = {a0, a1, a2};
  return segment_meets_triangle(p, q, a);
}

}  // namespace head_recon
