#include "head_recon/lip_contours.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "head_recon/exceptions.h"

using namespace head_recon;

namespace {

/// A patch of the cylinder of radius `radius` around the y axis, nu by nv cells over
/// u in [-u_extent, u_extent], v in [v0, v1], triangulated; cells listed in `skip` (i, j)
/// are left out. Vertex (i, j) has id offset + j * (nu + 1) + i.
struct Patch {
  Eigen::MatrixXd V;
  std::vector<Eigen::Vector3i> F;
};

void add_patch(Patch& p, double radius, int nu, int nv, double u_extent, double v0, double v1,
               const std::set<std::pair<int, int>>& skip) {
  const int offset = static_cast<int>(p.V.rows());
  p.V.conservativeResize(offset + (nu + 1) * (nv + 1), 3);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double u = -u_extent + 2 * u_extent * i / nu, v = v0 + (v1 - v0) * j / nv;
      p.V.row(offset + j * (nu + 1) + i) << radius * std::sin(u), v, radius * std::cos(u);
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      if (skip.count({i, j})) continue;
      const int a = offset + j * (nu + 1) + i, b = a + 1, c = a + nu + 2, d = a + nu + 1;
      p.F.push_back({a, b, c});
      p.F.push_back({a, c, d});
    }
}

Eigen::MatrixXi faces(const Patch& p) {
  Eigen::MatrixXi F(static_cast<Eigen::Index>(p.F.size()), 3);
  for (size_t k = 0; k < p.F.size(); ++k) F.row(static_cast<Eigen::Index>(k)) = p.F[k].transpose();
  return F;
}

constexpr int kNu = 24, kNv = 20, kSlitRow = 10, kSlitBegin = 6, kSlitEnd = 18;

/// A face-like patch with a mouth slit (cells kSlitBegin..kSlitEnd-1 of row kSlitRow
/// removed) and, behind it, a mouth bag: a smaller patch whose rims face the slit.
Patch mouth(bool with_bag) {
  Patch p;
  std::set<std::pair<int, int>> slit;
  for (int i = kSlitBegin; i < kSlitEnd; ++i) slit.insert({i, kSlitRow});
  add_patch(p, 1.0, kNu, kNv, 0.6, -0.5, 0.5, slit);
  if (with_bag) add_patch(p, 0.8, 12, 4, 0.3, -0.1, 0.1, {});
  return p;
}

int vertex(int i, int j) { return j * (kNu + 1) + i; }

LipContourOptions window() {
  LipContourOptions o;
  o.u_min = -0.45;
  o.u_max = 0.45;
  o.v_min = -0.3;
  o.v_max = 0.3;
  return o;
}

}  // namespace

TEST(LipContours, FindsBothEdgesOfTheSlitSortedByX) {
  const Patch p = mouth(false);
  const LipContours c = find_lip_contours(p.V, faces(p), window());
  ASSERT_EQ(c.upper.size(), kSlitEnd - kSlitBegin - 1);
  ASSERT_EQ(c.lower.size(), kSlitEnd - kSlitBegin - 1);
  for (Eigen::Index k = 0; k < c.upper.size(); ++k) {
    EXPECT_EQ(c.upper[k], vertex(kSlitBegin + 1 + static_cast<int>(k), kSlitRow + 1));
    EXPECT_EQ(c.lower[k], vertex(kSlitBegin + 1 + static_cast<int>(k), kSlitRow));
  }
}

TEST(LipContours, TheMouthBagBehindTheLipsIsIgnored) {
  const Patch p = mouth(true);
  const LipContours c = find_lip_contours(p.V, faces(p), window());
  EXPECT_EQ(c.upper.size(), kSlitEnd - kSlitBegin - 1);
  EXPECT_EQ(c.lower.size(), kSlitEnd - kSlitBegin - 1);
  const int first_bag_vertex = (kNu + 1) * (kNv + 1);
  for (Eigen::Index k = 0; k < c.upper.size(); ++k) EXPECT_LT(c.upper[k], first_bag_vertex);
  // Without the visibility test the bag's rims (facing the slit) are taken for lips.
  LipContourOptions all = window();
  all.require_visible = false;
  const LipContours with_bag = find_lip_contours(p.V, faces(p), all);
  EXPECT_GT(with_bag.upper.size() + with_bag.lower.size(), c.upper.size() + c.lower.size());
}

TEST(LipContours, AClosedMouthIsAClearError) {
  Patch p;
  add_patch(p, 1.0, kNu, kNv, 0.6, -0.5, 0.5, {});
  try {
    find_lip_contours(p.V, faces(p), window());
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("parted mouth"), std::string::npos) << e.what();
  }
}

TEST(LipContours, BadWindowAndBadMeshAreRejected) {
  const Patch p = mouth(false);
  LipContourOptions empty = window();
  empty.u_min = 0.5;
  empty.u_max = 0.4;
  EXPECT_THROW(find_lip_contours(p.V, faces(p), empty), InvalidInput);
  LipContourOptions elsewhere = window();
  elsewhere.u_min = 2.0;
  elsewhere.u_max = 2.5;
  EXPECT_THROW(find_lip_contours(p.V, faces(p), elsewhere), InvalidInput);
  Eigen::MatrixXi bad = faces(p);
  bad(0, 0) = 1 << 20;
  EXPECT_THROW(find_lip_contours(p.V, bad, window()), InvalidInput);
}
