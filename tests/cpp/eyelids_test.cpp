// The generic's open eyes in the rough fit: each lid a region of its own while the targets
// keep the slit open, one field for both lids of an eye the targets close.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "head_recon/fit_steps.h"
#include "head_recon/head_template.h"
#include "helpers/synthetic_scan.h"

namespace head_recon {
namespace {

/// Moves the targets of the named points by offset.
void move(const HeadTemplate& t, Eigen::MatrixXd& targets, std::initializer_list<const char*> names,
          const Eigen::RowVector3d& offset) {
  for (const char* name : names) targets.row(t.index_of(name)) += offset;
}

/// The rough fit of the template with these targets.
Eigen::MatrixXd rough(const HeadTemplate& t, const Eigen::MatrixXd& targets) {
  FitState s;
  s.targets = targets;
  fit_rough(s, t, {});
  return s.rough.V;
}

/// Largest distance a vertex of ids moved from the template.
double moved(const HeadTemplate& t, const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  double most = 0;
  for (int v : ids) most = std::max(most, (V.row(v) - t.mesh.V.row(v)).norm());
  return most;
}

HeadTemplate without_lids(const HeadTemplate& t) {
  HeadTemplate plain = t;
  plain.lids = LidData{};
  return plain;
}

TEST(Eyelids, TheGenericHasOpenLidsWithMarginPointsOnThem) {
  const HeadTemplate& t = test::generic();
  for (const EyeLids* eye : {&t.lids.left, &t.lids.right}) {
    ASSERT_EQ(eye->margin_upper.size(), 7u);
    ASSERT_EQ(eye->margin_lower.size(), 7u);
    for (size_t i = 0; i < eye->margin_upper.size(); ++i)
      EXPECT_GT(t.mesh.V(eye->margin_upper[i], 1) - t.mesh.V(eye->margin_lower[i], 1), 0.004);
  }
  // The iBUG lid points are on the margins.
  const auto on = [&](const char* name, const std::vector<int>& margin) {
    const int v = t.points[static_cast<size_t>(t.index_of(name))].vertex;
    return std::find(margin.begin(), margin.end(), v) != margin.end();
  };
  EXPECT_TRUE(on("upper_lid_inner_left", t.lids.left.margin_upper));
  EXPECT_TRUE(on("lower_lid_outer_right", t.lids.right.margin_lower));
}

TEST(Eyelids, OpeningTheUpperLidsDoesNotDragTheLowerLids) {
  const HeadTemplate& t = test::generic();
  Eigen::MatrixXd targets = t.positions();
  move(t, targets,
       {"upper_lid_inner_left", "upper_lid_outer_left", "upper_lid_inner_right",
        "upper_lid_outer_right"},
       Eigen::RowVector3d(0, 0.003, 0));
  const Eigen::MatrixXd regions = rough(t, targets);
  const Eigen::MatrixXd one_field = rough(without_lids(t), targets);
  for (const EyeLids* eye : {&t.lids.left, &t.lids.right}) {
    // The upper margin opens (by the targets' 3 mm at its iBUG points, less towards the
    // canthi, which stay) ...
    for (size_t i = 0; i < eye->margin_upper.size(); ++i) {
      const int v = eye->margin_upper[i];
      const bool end = i == 0 || i + 1 == eye->margin_upper.size();
      EXPECT_GT(regions(v, 1) - t.mesh.V(v, 1), end ? 0.0008 : 0.0018) << i;
    }
    // ... and the lower margin stays, where one field over all centres drags it up.
    EXPECT_LT(moved(t, regions, eye->margin_lower), 1e-9);
    EXPECT_GT(moved(t, one_field, eye->margin_lower), 0.0003);
  }
}

TEST(Eyelids, AShutEyeMovesBothLidsInOneField) {
  // The left eye's upper lid points come down under its lower ones (a shut eye's landmarks
  // where the lids meet, by noise a little crossed); the right eye opens wider.
  const HeadTemplate& t = test::generic();
  Eigen::MatrixXd targets = t.positions();
  for (const char* side : {"inner", "outer"}) {
    const int up = t.index_of(std::string("upper_lid_") + side + "_left");
    const int down = t.index_of(std::string("lower_lid_") + side + "_left");
    targets.row(up) = targets.row(down) - Eigen::RowVector3d(0, 0.0005, 0);
  }
  move(t, targets, {"upper_lid_inner_right", "upper_lid_outer_right"},
       Eigen::RowVector3d(0, 0.003, 0));
  const Eigen::MatrixXd regions = rough(t, targets);
  const Eigen::MatrixXd one_field = rough(without_lids(t), targets);
  // The shut eye's lids are elsewhere, so they move exactly as with no lid regions at all ...
  for (const std::vector<int>* ids : {&t.lids.left.region_upper, &t.lids.left.region_lower})
    for (int v : *ids) EXPECT_EQ(regions.row(v), one_field.row(v)) << v;
  // ... the upper margin coming down to the lower one all along: met (here crossed, as the
  // targets are) at the landmarks, the slit under half the generic's between them and under
  // 70 % of it next to the canthi (the field is not local: the rough fit alone does not zip
  // the slit shut) ...
  const EyeLids& left = t.lids.left;
  for (size_t i = 0; i < left.margin_upper.size(); ++i) {
    const int up = left.margin_upper[i], down = left.margin_lower[i];
    const bool end = i == 0 || i + 1 == left.margin_upper.size();
    const double generic = t.mesh.V(up, 1) - t.mesh.V(down, 1);
    EXPECT_LT(regions(up, 1) - regions(down, 1), (end ? 0.7 : 0.45) * generic) << i;
  }
  // ... while the open eye's lower lid keeps out of its upper lid's field (the shut eye's lid
  // centres, elsewhere now, stay in it, but they hardly move it).
  EXPECT_LT(moved(t, regions, t.lids.right.margin_lower), 1e-5);
  EXPECT_GT(moved(t, one_field, t.lids.right.margin_lower), 0.0003);
}

}  // namespace
}  // namespace head_recon
