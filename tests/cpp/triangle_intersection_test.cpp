#include "head_recon/triangle_intersection.h"

#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

using namespace head_recon;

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
