#include "head_recon/mesh_info.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// Two meshes side by side as one (b's indices shifted past a's vertices).
Mesh disjoint_union(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, (b.V.rowwise() + Eigen::RowVector3d(5, 0, 0));
  m.F.resize(a.F.rows() + b.F.rows(), a.F.cols());
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

Mesh triangles(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Mesh m;
  m.V = V;
  m.F = F;
  return m;
}

}  // namespace

TEST(MeshInfo, TetrahedronIsClosedAndManifold) {
  const MeshInfo info = mesh_info(test::make_tetrahedron());
  EXPECT_EQ(info.n_vertices, 4);
  EXPECT_EQ(info.n_faces, 4);
  EXPECT_EQ(info.n_triangles, 4);
  EXPECT_EQ(info.n_quads, 0);
  EXPECT_EQ(info.n_edges, 6);
  EXPECT_EQ(info.boundary_edges, 0);
  EXPECT_EQ(info.boundary_loops, 0);
  EXPECT_EQ(info.non_manifold_edges, 0);
  EXPECT_EQ(info.non_manifold_vertices, 0);
  EXPECT_EQ(info.isolated_vertices, 0);
  EXPECT_EQ(info.components, 1);
  EXPECT_EQ(info.euler_characteristic, 2);
  EXPECT_FALSE(info.is_point_cloud);
  EXPECT_EQ(info.bbox_min, Eigen::Vector3d(-1, -1, -1));
  EXPECT_EQ(info.bbox_max, Eigen::Vector3d(1, 1, 1));
}

TEST(MeshInfo, QuadCubeCountsQuadEdgesNotDiagonals) {
  const MeshInfo info = mesh_info(test::make_cube_quads());
  EXPECT_EQ(info.n_quads, 6);
  EXPECT_EQ(info.n_triangles, 0);
  EXPECT_EQ(info.n_edges, 12);
  EXPECT_EQ(info.boundary_loops, 0);
  EXPECT_EQ(info.euler_characteristic, 2);
}

TEST(MeshInfo, GridHasOneBoundaryLoop) {
  for (bool quads : {true, false}) {
    const int nx = 5, ny = 3;
    const MeshInfo info = mesh_info(test::make_grid(nx, ny, quads));
    const int axis_edges = nx * (ny + 1) + ny * (nx + 1);
    EXPECT_EQ(info.n_vertices, (nx + 1) * (ny + 1));
    EXPECT_EQ(info.n_edges, axis_edges + (quads ? 0 : nx * ny));
    EXPECT_EQ(info.boundary_edges, 2 * (nx + ny));
    EXPECT_EQ(info.boundary_loops, 1);
    EXPECT_EQ(info.non_manifold_edges, 0);
    EXPECT_EQ(info.non_manifold_vertices, 0);
    EXPECT_EQ(info.components, 1);
    EXPECT_EQ(info.euler_characteristic, 1);
  }
}

TEST(MeshInfo, TwoSeparateGridsHaveTwoLoopsAndTwoComponents) {
  const Mesh grid = test::make_grid(4, 4, false);
  const MeshInfo info = mesh_info(disjoint_union(grid, grid));
  EXPECT_EQ(info.boundary_loops, 2);
  EXPECT_EQ(info.boundary_edges, 2 * 16);
  EXPECT_EQ(info.components, 2);
  EXPECT_EQ(info.euler_characteristic, 2);
  EXPECT_EQ(info.bbox_max.x(), 6.0);
}

TEST(MeshInfo, BookOfThreeTrianglesHasOneNonManifoldEdge) {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, -1, -1, 0;
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 0, 1, 3, 1, 0, 4;
  const MeshInfo info = mesh_info(triangles(V, F));
  EXPECT_EQ(info.n_edges, 7);
  EXPECT_EQ(info.non_manifold_edges, 1);
  EXPECT_EQ(info.non_manifold_vertices, 2);
  EXPECT_EQ(info.boundary_edges, 6);
  EXPECT_EQ(info.boundary_loops, 1);
  EXPECT_EQ(info.euler_characteristic, 1);
}

TEST(MeshInfo, IcosphereWithOneFaceRemovedHasATriangularHole) {
  const Mesh sphere = test::make_icosphere(2);
  const MeshInfo closed = mesh_info(sphere);
  EXPECT_EQ(closed.n_edges, 3 * sphere.F.rows() / 2);
  EXPECT_EQ(closed.boundary_loops, 0);
  EXPECT_EQ(closed.euler_characteristic, 2);
  const Mesh open = triangles(sphere.V, sphere.F.bottomRows(sphere.F.rows() - 1));
  const MeshInfo info = mesh_info(open);
  EXPECT_EQ(info.n_faces, sphere.F.rows() - 1);
  EXPECT_EQ(info.n_edges, closed.n_edges);
  EXPECT_EQ(info.boundary_edges, 3);
  EXPECT_EQ(info.boundary_loops, 1);
  EXPECT_EQ(info.non_manifold_vertices, 0);
  EXPECT_EQ(info.euler_characteristic, 1);
}

TEST(MeshInfo, BowTieVertexIsNonManifold) {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 3, 4;
  const MeshInfo info = mesh_info(triangles(V, F));
  EXPECT_EQ(info.non_manifold_edges, 0);
  EXPECT_EQ(info.non_manifold_vertices, 1);
  EXPECT_EQ(info.components, 1);
  EXPECT_EQ(info.boundary_edges, 6);
}

TEST(MeshInfo, InconsistentOrientationIsStillManifold) {
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const MeshInfo consistent = mesh_info(triangles(V, F));
  F.row(1) << 0, 3, 2;  // the shared edge 0-2 now runs the same way in both faces
  const MeshInfo flipped = mesh_info(triangles(V, F));
  for (const MeshInfo& info : {consistent, flipped}) {
    EXPECT_EQ(info.n_edges, 5);
    EXPECT_EQ(info.non_manifold_vertices, 0);
    EXPECT_EQ(info.boundary_loops, 1);
  }
}

TEST(MeshInfo, IsolatedVerticesAndDegenerateFaces) {
  Mesh m = test::make_tetrahedron();
  m.V.conservativeResize(6, 3);
  m.V.row(4) << 3, 0, 0;
  m.V.row(5) << 0, 4, 0;
  const MeshInfo info = mesh_info(m);
  EXPECT_EQ(info.isolated_vertices, 2);
  EXPECT_EQ(info.components, 1);
  EXPECT_EQ(info.euler_characteristic, 4);
  EXPECT_EQ(info.bbox_max, Eigen::Vector3d(3, 4, 1));

  Eigen::MatrixXi F(1, 3);
  F << 4, 4, 5;
  const MeshInfo degenerate = mesh_info(triangles(m.V, F));
  EXPECT_EQ(degenerate.degenerate_faces, 1);
  EXPECT_EQ(degenerate.n_edges, 1);
}

TEST(MeshInfo, PointCloudHasNoEdgesAndOnlyIsolatedVertices) {
  Mesh cloud;
  cloud.V = Eigen::MatrixXd::Random(20, 3);
  cloud.F.resize(0, 3);
  const MeshInfo info = mesh_info(cloud);
  EXPECT_TRUE(info.is_point_cloud);
  EXPECT_EQ(info.n_faces, 0);
  EXPECT_EQ(info.n_edges, 0);
  EXPECT_EQ(info.isolated_vertices, 20);
  EXPECT_EQ(info.components, 0);
  EXPECT_EQ(info.euler_characteristic, 20);
  EXPECT_EQ(info.bbox_min, cloud.V.colwise().minCoeff().transpose());
}

TEST(MeshInfo, MixedTrianglesAndQuads) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0, 0;
  m.F.resize(2, 4);
  m.F << 0, 1, 2, 3, 1, 4, 2, -1;
  const MeshInfo info = mesh_info(m);
  EXPECT_EQ(info.n_quads, 1);
  EXPECT_EQ(info.n_triangles, 1);
  EXPECT_EQ(info.n_edges, 6);
  EXPECT_EQ(info.boundary_edges, 5);
  EXPECT_EQ(info.euler_characteristic, 1);
}

TEST(MeshInfo, InvalidMeshThrows) {
  Mesh m = test::make_tetrahedron();
  m.F(2, 1) = 11;
  EXPECT_THROW(mesh_info(m), InvalidInput);
  EXPECT_THROW(mesh_info(Mesh{}), InvalidInput);
}

TEST(MeshInfo, JsonCarriesEveryFieldByItsName) {
  const MeshInfo info = mesh_info(test::make_cube_quads());
  const auto j = nlohmann::json::parse(mesh_info_json(info));
  EXPECT_EQ(j.size(), 16u);
  EXPECT_EQ(j["n_vertices"], info.n_vertices);
  EXPECT_EQ(j["n_quads"], 6);
  EXPECT_EQ(j["n_edges"], 12);
  EXPECT_EQ(j["boundary_loops"], 0);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["euler_characteristic"], 2);
  EXPECT_EQ(j["is_point_cloud"], false);
  EXPECT_EQ(j["bbox_min"][2].get<double>(), info.bbox_min.z());
  EXPECT_EQ(j["bbox_max"][0].get<double>(), info.bbox_max.x());
  EXPECT_EQ(mesh_info_json(info).find('\n'), std::string::npos);
  EXPECT_NE(mesh_info_json(info, 2).find('\n'), std::string::npos);
}
