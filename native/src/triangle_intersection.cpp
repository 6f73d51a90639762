#include "head_recon/triangle_intersection.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Intersections_3/Point_3_Segment_3.h>
#include <CGAL/Intersections_3/Point_3_Triangle_3.h>
#include <CGAL/Intersections_3/Segment_3_Segment_3.h>
#include <CGAL/Intersections_3/Segment_3_Triangle_3.h>
#include <CGAL/Intersections_3/Triangle_3_Triangle_3.h>
#include <cmath>
#include <initializer_list>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

// Filtered exact predicates: interval arithmetic first, exact arithmetic only when the
// interval cannot decide a sign. The corners enter as the doubles they are (no rounding).
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;

Point to_point(const Eigen::Vector3d& p) { return Point(p.x(), p.y(), p.z()); }

bool finite(const Eigen::Vector3d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// The point set of a closed triangle of any shape: a triangle, or for collinear corners the
// segment between the two outer ones, or one point. CGAL's tests take non-degenerate shapes
// only, so each pair is dispatched on the shapes it is.
struct Shape {
  int dimension;  // 0: corner[0]; 1: the segment corner[0] corner[1]; 2: the triangle
  Point corner[3];
};

Shape segment_shape(const Point& p, const Point& q) {
  if (p == q) return {0, {p, p, p}};
  return {1, {p, q, q}};
}

// Corners are collinear iff the three coordinate-plane projections of the triangle are all
// degenerate (the cross product's components are their orientations). Orientation_2 is
// statically filtered (a double-precision determinant with an error bound first), which
// makes this cheaper than Collinear_3 for the common non-degenerate triangle.
bool collinear(const Point& a, const Point& b, const Point& c) {
  using P2 = Kernel::Point_2;
  return CGAL::orientation(P2(a.x(), a.y()), P2(b.x(), b.y()), P2(c.x(), c.y())) ==
             CGAL::COLLINEAR &&
         CGAL::orientation(P2(a.y(), a.z()), P2(b.y(), b.z()), P2(c.y(), c.z())) ==
             CGAL::COLLINEAR &&
         CGAL::orientation(P2(a.x(), a.z()), P2(b.x(), b.z()), P2(c.x(), c.z())) ==
             CGAL::COLLINEAR;
}

Shape triangle_shape(const Point& a, const Point& b, const Point& c) {
  if (!collinear(a, b, c)) return {2, {a, b, c}};
  // The outer corners are the two the third lies between (coincident corners included).
  if (CGAL::collinear_are_ordered_along_line(b, a, c)) return segment_shape(b, c);
  if (CGAL::collinear_are_ordered_along_line(a, b, c)) return segment_shape(a, c);
  return segment_shape(a, b);
}

// Whether two shapes share a point: CGAL's do_intersect for the pair of kinds they are.
bool shapes_meet(const Shape& s, const Shape& t) {
  if (s.dimension > t.dimension) return shapes_meet(t, s);
  const Point* p = s.corner;
  const Point* q = t.corner;
  if (s.dimension == 0) {
    if (t.dimension == 0) return p[0] == q[0];
    if (t.dimension == 1) return CGAL::do_intersect(p[0], Kernel::Segment_3(q[0], q[1]));
    return CGAL::do_intersect(p[0], Kernel::Triangle_3(q[0], q[1], q[2]));
  }
  const Kernel::Segment_3 segment(p[0], p[1]);
  if (s.dimension == 1) {
    if (t.dimension == 1) return CGAL::do_intersect(segment, Kernel::Segment_3(q[0], q[1]));
    return CGAL::do_intersect(segment, Kernel::Triangle_3(q[0], q[1], q[2]));
  }
  return CGAL::do_intersect(Kernel::Triangle_3(p[0], p[1], p[2]),
                            Kernel::Triangle_3(q[0], q[1], q[2]));
}

// True if every point lies strictly on one side of the plane through a, b, c: then none
// meets the triangle (a, b, c). Never for collinear a, b, c (every orientation is zero). The
// test most candidate pairs of a mesh end at, before their shapes are classified.
bool one_side(const Point& a, const Point& b, const Point& c,
              std::initializer_list<const Point*> points) {
  const CGAL::Orientation first = CGAL::orientation(a, b, c, **points.begin());
  if (first == CGAL::COPLANAR) return false;
  for (auto p = points.begin() + 1; p != points.end(); ++p)
    if (CGAL::orientation(a, b, c, **p) != first) return false;
  return true;
}

}  // namespace

bool triangles_intersect(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2, const Eigen::Vector3d& b0,
                         const Eigen::Vector3d& b1, const Eigen::Vector3d& b2) {
  // The exact fallback cannot represent NaN or Inf.
  if (!(finite(a0) && finite(a1) && finite(a2) && finite(b0) && finite(b1) && finite(b2)))
    throw InvalidInput("triangles_intersect: a corner holds NaN or Inf");
  const Point a[3] = {to_point(a0), to_point(a1), to_point(a2)};
  const Point b[3] = {to_point(b0), to_point(b1), to_point(b2)};
  if (one_side(a[0], a[1], a[2], {&b[0], &b[1], &b[2]}) ||
      one_side(b[0], b[1], b[2], {&a[0], &a[1], &a[2]}))
    return false;
  return shapes_meet(triangle_shape(a[0], a[1], a[2]), triangle_shape(b[0], b[1], b[2]));
}

bool segment_intersects_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                 const Eigen::Vector3d& a2) {
  if (!(finite(p) && finite(q) && finite(a0) && finite(a1) && finite(a2)))
    throw InvalidInput("segment_intersects_triangle: a point holds NaN or Inf");
  const Point s[2] = {to_point(p), to_point(q)};
  const Point a[3] = {to_point(a0), to_point(a1), to_point(a2)};
  if (one_side(a[0], a[1], a[2], {&s[0], &s[1]})) return false;
  return shapes_meet(segment_shape(s[0], s[1]), triangle_shape(a[0], a[1], a[2]));
}

}  // namespace head_recon
