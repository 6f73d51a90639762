#include "head_recon/triangle_intersection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <vector>

#include "head_recon/exceptions.h"

using namespace head_recon;

namespace {

using Vec3 = Eigen::Vector3d;

// The answer for every order of the corners and both orders of the triangles.
void expect_all_orders(const Vec3 (&a)[3], const Vec3 (&b)[3], bool expected, int c) {
  for (int r = 0; r < 3; ++r) {
    const Vec3 &a0 = a[r], &a1 = a[(r + 1) % 3], &a2 = a[(r + 2) % 3];
    EXPECT_EQ(triangles_intersect(a0, a1, a2, b[0], b[1], b[2]), expected) << "case " << c;
    EXPECT_EQ(triangles_intersect(b[2], b[1], b[0], a0, a2, a1), expected) << "case " << c;
  }
}

// Two triangles standing on either side of the vertical plane through (x1, y1) and (x2, y2),
// with an edge each over that segment: they meet only where those edges cross. With
// `cross` A's edge runs from above B's to below it; without, it ends one ulp above B's. The
// coordinates are arbitrary doubles, so the corners' orientations are rounded in double
// precision.
void standing_pair(std::mt19937& rng, bool cross, Vec3 (&a)[3], Vec3 (&b)[3]) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double x1 = u(rng), y1 = u(rng), x2 = u(rng), y2 = u(rng);
  const double z1 = u(rng), z2 = u(rng), d1 = 0.5 + u(rng) * 0.25, d2 = 0.5 + u(rng) * 0.25;
  const Eigen::Vector2d side(-(y2 - y1), x2 - x1);  // normal of the vertical plane
  const Eigen::Vector2d mid(0.5 * (x1 + x2), 0.5 * (y1 + y2));
  a[0] = Vec3(x1, y1, z1 + d1);
  a[1] = Vec3(x2, y2, z2 - d2);
  b[0] = Vec3(x1, y1, z1 - d1);
  const double below = std::nextafter(a[1].z(), -std::numeric_limits<double>::infinity());
  b[1] = Vec3(x2, y2, cross ? z2 + d2 : below);
  a[2] << mid + 0.7 * side, u(rng);
  b[2] << mid - 0.7 * side, u(rng);
}

}  // namespace

TEST(TrianglesIntersect, KnownConfigurations) {
  const Eigen::Vector3d a0(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
  struct Case {
    Eigen::Vector3d b0, b1, b2;
    bool expected;
  };
  const std::vector<Case> cases = {
      // a vertical triangle through the segment x = y = 0.25: pierces A
      {{0.25, 0.25, -1}, {0.25, 0.25, 1}, {2, 2, 0}, true},
      // the same through x = y = 0.6 (outside A, x + y > 1): misses
      {{0.6, 0.6, -1}, {0.6, 0.6, 1}, {2, 2, 0}, false},
      // the first one moved away
      {{5.25, 0.25, -1}, {5.25, 0.25, 1}, {7, 2, 0}, false},
      // parallel to A, just above it
      {{0, 0, 1e-9}, {1, 0, 1e-9}, {0, 1, 1e-9}, false},
      // touching A only at its corner (1, 0, 0)
      {{1, 0, 0}, {2, 0, 1}, {2, 0, -1}, true},
      // touching A's hypotenuse at its midpoint with a corner
      {{0.5, 0.5, 0}, {1, 1, 1}, {1, 1, -1}, true},
      // coplanar, overlapping
      {{0.2, 0.2, 0}, {1.2, 0.2, 0}, {0.2, 1.2, 0}, true},
      // coplanar, inside A
      {{0.1, 0.1, 0}, {0.2, 0.1, 0}, {0.1, 0.2, 0}, true},
      // coplanar, apart
      {{2, 2, 0}, {3, 2, 0}, {2, 3, 0}, false},
      // degenerate (a segment) crossing A
      {{0.3, 0.3, -1}, {0.3, 0.3, 1}, {0.3, 0.3, 0.5}, true},
      // degenerate (a segment) passing beside A
      {{0.8, 0.8, -1}, {0.8, 0.8, 1}, {0.8, 0.8, 0.5}, false},
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    EXPECT_EQ(triangles_intersect(a0, a1, a2, k.b0, k.b1, k.b2), k.expected) << "case " << c;
    EXPECT_EQ(triangles_intersect(k.b0, k.b1, k.b2, a0, a1, a2), k.expected)
        << "case " << c << " swapped";
    EXPECT_EQ(triangles_intersect(a2, a0, a1, k.b1, k.b0, k.b2), k.expected)
        << "case " << c << " reordered";
  }
}

// Pairs that touch at one point and pairs one ulp apart: decided exactly, every one.
TEST(TrianglesIntersect, ExactContactsOfStandingPairs) {
  std::mt19937 rng(7);
  for (int c = 0; c < 200; ++c) {
    Vec3 a[3], b[3];
    standing_pair(rng, true, a, b);
    expect_all_orders(a, b, true, c);
    standing_pair(rng, false, a, b);
    expect_all_orders(a, b, false, c);
  }
}

TEST(TrianglesIntersect, CornerExactlyOnAVerticalTriangle) {
  // A stands in the vertical plane through (x1, y1) and (x2, y2); B's corner (x2, y2, w) lies
  // in that plane, on A's closed side x2 when w is within A's heights there.
  const double x1 = 0.1234567, y1 = -0.7654321, x2 = 0.3141592, y2 = 0.2718281;
  const Vec3 a[3] = {{x1, y1, -0.3}, {x2, y2, -0.2}, {x2, y2, 0.45}};
  const Vec3 far(0.9, -0.8, 0.7);
  for (const double w : {-0.2, 0.1, 0.45}) {
    const Vec3 b[3] = {{x2, y2, w}, far, far + Vec3(0.1, 0.3, -0.2)};
    expect_all_orders(a, b, true, int(w * 100));
  }
  for (const double w : {-0.2000001, 0.4500001}) {
    const Vec3 b[3] = {{x2, y2, w}, far, far + Vec3(0.1, 0.3, -0.2)};
    expect_all_orders(a, b, false, int(w * 100));
  }
}

TEST(TrianglesIntersect, DegenerateTrianglesAreTheirPointSets) {
  const Vec3 a[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  // Collinear corners, the middle one listed first: the segment from (0.2, 0.2, -1) to
  // (0.2, 0.2, 1) pierces A; one from (2, 2, -1) to (2, 2, 1) misses it.
  const Vec3 pierce[3] = {{0.2, 0.2, 0.5}, {0.2, 0.2, -1}, {0.2, 0.2, 1}};
  expect_all_orders(a, pierce, true, 0);
  const Vec3 beside[3] = {{2, 2, 0.5}, {2, 2, -1}, {2, 2, 1}};
  expect_all_orders(a, beside, false, 1);
  // Two coincident corners and a third: the segment between them.
  const Vec3 doubled[3] = {{0.5, 0.5, 0}, {0.5, 0.5, 0}, {0.9, 0.9, 0}};
  expect_all_orders(a, doubled, true, 2);  // touches the hypotenuse at (0.5, 0.5, 0)
  // One point, on A or just off it.
  const Vec3 point[3] = {{0.25, 0.25, 0}, {0.25, 0.25, 0}, {0.25, 0.25, 0}};
  expect_all_orders(a, point, true, 3);
  const Vec3 above[3] = {{0.25, 0.25, 1e-300}, {0.25, 0.25, 1e-300}, {0.25, 0.25, 1e-300}};
  expect_all_orders(a, above, false, 4);
  // Both degenerate: crossing segments, parallel segments, a point on a segment.
  const Vec3 s1[3] = {{0, 0, 0}, {1, 1, 1}, {0.5, 0.5, 0.5}};
  const Vec3 s2[3] = {{1, 0, 0}, {0, 1, 1}, {1, 0, 0}};
  expect_all_orders(s1, s2, true, 5);
  const Vec3 s3[3] = {{1, 0, 0}, {2, 1, 1}, {1, 0, 0}};
  expect_all_orders(s1, s3, false, 6);
  const Vec3 p[3] = {{0.75, 0.75, 0.75}, {0.75, 0.75, 0.75}, {0.75, 0.75, 0.75}};
  expect_all_orders(s1, p, true, 7);
}

TEST(TrianglesIntersect, CoplanarContacts) {
  const Vec3 a[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const Vec3 corner[3] = {{1, 0, 0}, {2, 0, 0}, {2, 1, 0}};  // shares the corner (1, 0, 0)
  expect_all_orders(a, corner, true, 0);
  const Vec3 side[3] = {{0.2, 0, 0}, {0.6, 0, 0}, {0.4, -1, 0}};  // on the side y = 0
  expect_all_orders(a, side, true, 1);
  const Vec3 gap[3] = {{0.2, -1e-12, 0}, {0.6, -1e-12, 0}, {0.4, -1, 0}};
  expect_all_orders(a, gap, false, 2);
}

TEST(SegmentIntersectsTriangle, KnownConfigurations) {
  const Vec3 a0(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
  struct Case {
    Vec3 p, q;
    bool expected;
  };
  const std::vector<Case> cases = {
      {{0.2, 0.2, -1}, {0.2, 0.2, 1}, true},      // pierces A
      {{0.7, 0.7, -1}, {0.7, 0.7, 1}, false},     // pierces A's plane beside A
      {{0.2, 0.2, 0}, {0.3, 0.5, 1}, true},       // starts on A
      {{0.2, 0.2, 1e-9}, {0.3, 0.5, 1}, false},   // starts just above A
      {{-1, 0.5, 0}, {2, 0.5, 0}, true},          // in A's plane, across it
      {{-1, 2, 0}, {2, 2, 0}, false},             // in A's plane, beside it
      {{0.1, 0.1, 0}, {0.2, 0.1, 0}, true},       // in A's plane, inside it
      {{0.5, 0.5, -1}, {0.5, 0.5, 1}, true},      // through the hypotenuse
      {{0.3, 0.3, 0}, {0.3, 0.3, 0}, true},       // a point on A
      {{0.3, 0.3, 0.1}, {0.3, 0.3, 0.1}, false},  // a point above A
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    EXPECT_EQ(segment_intersects_triangle(k.p, k.q, a0, a1, a2), k.expected) << "case " << c;
    EXPECT_EQ(segment_intersects_triangle(k.q, k.p, a2, a1, a0), k.expected)
        << "case " << c << " reversed";
  }
  // A degenerate triangle is its longest side.
  EXPECT_TRUE(segment_intersects_triangle({0, 0.5, -1}, {0, 0.5, 1}, {0, 0, 0}, {0, 1, 0},
                                          {0, 0.3, 0}));
  EXPECT_FALSE(segment_intersects_triangle({0, 1.5, -1}, {0, 1.5, 1}, {0, 0, 0}, {0, 1, 0},
                                           {0, 0.3, 0}));
}

TEST(TrianglesIntersect, NonFiniteCornersThrowInvalidInput) {
  const Vec3 a0(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(triangles_intersect(a0, a1, a2, {nan, 0, 0}, a1, a2), InvalidInput);
  EXPECT_THROW(triangles_intersect({0, inf, 0}, a1, a2, a0, a1, a2), InvalidInput);
  EXPECT_THROW(segment_intersects_triangle(a0, {0, 0, -inf}, a0, a1, a2), InvalidInput);
  EXPECT_THROW(segment_intersects_triangle(a0, a1, a0, a1, {nan, nan, nan}), InvalidInput);
}
