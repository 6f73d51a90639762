#include "head_recon/mesh.h"

#include <gtest/gtest.h>

#include <limits>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

TEST(Mesh, TriangulateSplitsQuadsAndKeepsTriangles) {
  Eigen::MatrixXi F(2, 4);
  F << 0, 1, 2, 3, 4, 5, 6, -1;
  Eigen::VectorXi source;
  const Eigen::MatrixXi T = triangulate(F, &source);
  ASSERT_EQ(T.rows(), 3);
  EXPECT_EQ(T.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(T.row(2), Eigen::RowVector3i(4, 5, 6));
  EXPECT_EQ(source, Eigen::Vector3i(0, 0, 1));
}

TEST(Mesh, VertexNormalsOfSpherePointOutwards) {
  const Mesh sphere = test::make_icosphere(2);
  const Eigen::MatrixXd N = vertex_normals(sphere.V, sphere.F);
  for (Eigen::Index v = 0; v < N.rows(); ++v) {
    EXPECT_NEAR(N.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(N.row(v).dot(sphere.V.row(v)), 0.99);
  }
}

TEST(Mesh, VertexNormalsRejectOutOfRangeFaces) {
  Mesh mesh = test::make_tetrahedron();
  mesh.F(0, 1) = 99;
  EXPECT_THROW(vertex_normals(mesh.V, mesh.F), InvalidInput);
}

TEST(Mesh, ValidateRejectsNonFiniteEmptyAndOutOfRange) {
  Mesh mesh = test::make_tetrahedron();
  EXPECT_NO_THROW(validate_mesh(mesh, "tet"));
  Mesh nan = mesh;
  nan.V(2, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(validate_mesh(nan, "tet"), InvalidInput);
  Mesh bad = mesh;
  bad.F(3, 2) = 4;
  try {
    validate_mesh(bad, "tet");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(validate_mesh(Mesh{}, "empty"), InvalidInput);
}
