#include "head_recon/scan_simulation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/scan_surface.h"
#include "head_recon/topology.h"
#include "helpers/meshes.h"

using namespace head_recon;
using namespace head_recon::test;

namespace {

// Options with a single sensor infinitely far along `direction`, nothing else.
ScanSimulationOptions one_sensor(const Eigen::RowVector3d& direction) {
  ScanSimulationOptions o;
  o.sensor_directions = direction;
  return o;
}

// Mean and extreme edge lengths of a face matrix.
struct EdgeLengths {
  double mean = 0, min = 0, max = 0;
};

EdgeLengths edge_lengths(const Mesh& m) {
  const EdgeTopology topology = edge_topology(m.F, m.V.rows());
  EdgeLengths e{0, 1e300, 0};
  for (Eigen::Index k = 0; k < topology.n_edges(); ++k) {
    const double l = (m.V.row(topology.ends(k, 0)) - m.V.row(topology.ends(k, 1))).norm();
    e.mean += l / double(topology.n_edges());
    e.min = std::min(e.min, l);
    e.max = std::max(e.max, l);
  }
  return e;
}

std::size_t boundary_loop_count(const Mesh& m) {
  return boundary_loops(m.F, edge_topology(m.F, m.V.rows())).size();
}

}  // namespace

TEST(ScanSimulation, RigPresetsAreUnitDirectionsTowardsTheFaceAndTheSides) {
  const Eigen::MatrixXd front = scan_rig(ScanRig::front);
  ASSERT_EQ(front.rows(), 5);
  EXPECT_TRUE(front.row(0).isApprox(Eigen::RowVector3d(0, 0, 1)));
  const Eigen::MatrixXd wide = scan_rig(ScanRig::ear_to_ear);
  ASSERT_EQ(wide.rows(), 12);
  EXPECT_TRUE(wide.topRows(5).isApprox(front));
  for (Eigen::Index s = 0; s < wide.rows(); ++s) EXPECT_NEAR(wide.row(s).norm(), 1.0, 1e-12);
  // Sensors near either ear (|x| > 0.95) and one well below the chin.
  EXPECT_GT(wide.col(0).maxCoeff(), 0.95);
  EXPECT_LT(wide.col(0).minCoeff(), -0.95);
  EXPECT_LT(wide.col(1).minCoeff(), -0.8);
  EXPECT_LT(front.col(0).maxCoeff(), 0.6);
}

TEST(ScanSimulation, ASphereSeenFromTheFrontKeepsWhatFacesTheSensors) {
  const Mesh sphere = make_icosphere(4, 1.0);
  const SimulatedScan s = simulate_scan(sphere.V, sphere.F, one_sensor({0, 0, 1}));
  ASSERT_GT(s.covered.size(), 0);
  EXPECT_TRUE(std::is_sorted(s.covered.data(), s.covered.data() + s.covered.size()));
  const std::set<int> covered(s.covered.data(), s.covered.data() + s.covered.size());
  const double cos80 = std::cos(80.0 * M_PI / 180.0);
  const Eigen::MatrixXd N = vertex_normals(sphere.V, sphere.F);
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    // Seen: the normal within 80 degrees of +z (a margin for the faces at the rim).
    if (N(v, 2) > cos80 + 0.05) {
      EXPECT_TRUE(covered.count(int(v))) << v;
    }
    if (N(v, 2) <= cos80) {
      EXPECT_FALSE(covered.count(int(v))) << v;
    }
  }
  // The truth's faces unchanged: the scan is the covered vertices in order, one border.
  ASSERT_EQ(s.scan.V.rows(), s.covered.size());
  for (Eigen::Index i = 0; i < s.covered.size(); ++i)
    EXPECT_EQ(s.scan.V.row(i), sphere.V.row(s.covered[i]));
  EXPECT_EQ(boundary_loop_count(s.scan), 1u);
  EXPECT_GE(s.seen_vertices, s.covered.size());
  EXPECT_GT(s.seconds, 0.0);
  EXPECT_EQ(s.remesh_seconds, 0.0);
}

TEST(ScanSimulation, AnOccluderHidesWhatLiesBehindIt) {
  // A plate (1 by 1 at z = 0) under a small plate at z = 0.5 over [0.3, 0.6]^2: seen from
  // +z the shadow is no scan; from the side at 60 degrees the shadow moves.
  Mesh back = make_grid(30, 30, false), front = make_grid(6, 6, false);
  front.V = (front.V * 0.3).rowwise() + Eigen::RowVector3d(0.3, 0.3, 0.5);
  Mesh both;
  both.V.resize(back.V.rows() + front.V.rows(), 3);
  both.V << back.V, front.V;
  both.F.resize(back.F.rows() + front.F.rows(), 3);
  both.F << back.F, (front.F.array() + int(back.V.rows())).matrix();
  const SimulatedScan s = simulate_scan(both.V, both.F, one_sensor({0, 0, 1}));
  int shadowed = 0, outside = 0;
  for (Eigen::Index i = 0; i < s.covered.size(); ++i) {
    ASSERT_LT(s.covered[i], back.V.rows());  // the largest piece: the back plate
    const Eigen::RowVector3d p = both.V.row(s.covered[i]);
    if (p.x() > 0.31 && p.x() < 0.59 && p.y() > 0.31 && p.y() < 0.59)
      ++shadowed;
    else
      ++outside;
  }
  EXPECT_EQ(shadowed, 0);
  EXPECT_GT(outside, 700);
  EXPECT_EQ(boundary_loop_count(s.scan), 2u);  // its border and the shadow's

  // The same seen from 10 degrees off the normal: the shadow shifts by 0.5 tan(10) = 0.09.
  const Eigen::RowVector3d tilted(std::sin(10 * M_PI / 180), 0, std::cos(10 * M_PI / 180));
  const SimulatedScan t = simulate_scan(both.V, both.F, one_sensor(tilted));
  const std::set<int> covered(t.covered.data(), t.covered.data() + t.covered.size());
  for (Eigen::Index v = 0; v < back.V.rows(); ++v) {
    const double x = back.V(v, 0), y = back.V(v, 1);
    if (y > 0.33 && y < 0.57 && x > 0.33 - 0.088 + 0.02 && x < 0.57 - 0.088 - 0.02) {
      EXPECT_FALSE(covered.count(int(v))) << x << " " << y;
    }
    if (y > 0.33 && y < 0.57 && x > 0.6 && x < 0.9) {
      EXPECT_TRUE(covered.count(int(v))) << x << " " << y;
    }
  }
}

TEST(ScanSimulation, SurfaceMetAtMoreThanTheIncidenceLimitIsNotSeen) {
  const Mesh plate = make_grid(10, 10, true);
  const auto at = [](double degrees) {
    return Eigen::RowVector3d(std::sin(degrees * M_PI / 180), 0, std::cos(degrees * M_PI / 180));
  };
  EXPECT_EQ(simulate_scan(plate.V, plate.F, one_sensor(at(75))).covered.size(), plate.V.rows());
  EXPECT_THROW(simulate_scan(plate.V, plate.F, one_sensor(at(85))), InvalidInput);
  ScanSimulationOptions wide = one_sensor(at(85));
  wide.max_incidence_deg = 88;
  EXPECT_EQ(simulate_scan(plate.V, plate.F, wide).covered.size(), plate.V.rows());
  // From behind nothing faces the sensor.
  EXPECT_THROW(simulate_scan(plate.V, plate.F, one_sensor({0, 0, -1})), InvalidInput);
}

TEST(ScanSimulation, NearbySensorsSeeLessOfASphereThanFarOnes) {
  // A sensor 1.5 radii from the centre sees the cap within acos(1/1.5) = 48 degrees; one
  // infinitely far sees up to the 80-degree incidence limit.
  const Mesh sphere = make_icosphere(4, 1.0);
  ScanSimulationOptions near = one_sensor({0, 0, 1});
  near.sensor_distance = 1.5;
  const SimulatedScan s = simulate_scan(sphere.V, sphere.F, near);
  for (Eigen::Index i = 0; i < s.covered.size(); ++i)
    EXPECT_GT(sphere.V(s.covered[i], 2), std::cos(48.2 * M_PI / 180) - 1e-9);
  EXPECT_LT(s.covered.size(),
            simulate_scan(sphere.V, sphere.F, one_sensor({0, 0, 1})).covered.size());
}

TEST(ScanSimulation, CropPlanesKeepTheSideTheirNormalsPointTo) {
  const Mesh sphere = make_icosphere(3, 1.0);
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.sensor_directions = scan_rig(ScanRig::ear_to_ear);
  o.crop_points = Eigen::RowVector3d(0, -0.2, 0);
  o.crop_normals = Eigen::RowVector3d(0, 1, 0);
  const SimulatedScan s = simulate_scan(sphere.V, sphere.F, o);
  ASSERT_GT(s.covered.size(), 50);
  for (Eigen::Index i = 0; i < s.covered.size(); ++i) EXPECT_GE(sphere.V(s.covered[i], 1), -0.2);
  // Two planes whose kept sides do not meet leave nothing.
  o.crop_points.resize(2, 3);
  o.crop_normals.resize(2, 3);
  o.crop_points << 0, 0.5, 0, 0, -0.5, 0;
  o.crop_normals << 0, 1, 0, 0, -1, 0;
  EXPECT_THROW(simulate_scan(sphere.V, sphere.F, o), InvalidInput);
}

TEST(ScanSimulation, ABowTieIsCutAndTheLargestPieceKept) {
  // Two plates touching at one corner vertex: one piece of 100 quads, one of 4; the shared
  // corner is a bow-tie (four boundary edges), so its faces go and the larger plate stays.
  Mesh big = make_grid(10, 10, true), small = make_grid(2, 2, true);
  small.V = (small.V * 0.2).rowwise() + Eigen::RowVector3d(1.0, 1.0, 0.0);
  Mesh both;
  both.V.resize(big.V.rows() + small.V.rows() - 1, 3);
  both.V << big.V, small.V.bottomRows(small.V.rows() - 1);
  Eigen::MatrixXi sf = small.F.array() + int(big.V.rows()) - 1;
  for (Eigen::Index f = 0; f < sf.rows(); ++f)
    for (int k = 0; k < 4; ++k)
      if (small.F(f, k) == 0) sf(f, k) = int(big.V.rows()) - 1;  // the shared corner (1, 1)
  both.F.resize(big.F.rows() + sf.rows(), 4);
  both.F << big.F, sf;
  const SimulatedScan s = simulate_scan(both.V, both.F, one_sensor({0, 0, 1}));
  EXPECT_EQ(s.scan.F.rows(), big.F.rows() - 1);  // the bow-tie's quad of the big plate went too
  EXPECT_EQ(s.covered.size(), big.V.rows() - 1);
  EXPECT_EQ(s.covered.maxCoeff(), big.V.rows() - 2);
}

TEST(ScanSimulation, RemeshingGivesTheScanItsOwnTessellationOnTheSameSurface) {
  const Mesh plate = make_grid(10, 10, true);  // 0.1 edges
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.edge_length = 0.03;
  const SimulatedScan s = simulate_scan(plate.V, plate.F, o);
  ASSERT_EQ(s.scan.F.cols(), 3);
  const EdgeLengths e = edge_lengths(s.scan);
  EXPECT_GT(e.mean, 0.8 * 0.03);
  EXPECT_LT(e.mean, 1.25 * 0.03);
  EXPECT_LT(e.max, 0.03 * 4.0 / 3.0 + 1e-9);
  EXPECT_GT(s.scan.V.rows(), 1000);
  EXPECT_GT(s.remesh_seconds, 0.0);
  EXPECT_EQ(s.covered.size(), plate.V.rows());
  int on_truth_vertex = 0;
  for (Eigen::Index v = 0; v < s.scan.V.rows(); ++v) {
    EXPECT_NEAR(s.scan.V(v, 2), 0.0, 1e-12);
    const Eigen::RowVector3d p = s.scan.V.row(v);
    EXPECT_GE(p.x(), -1e-12);
    EXPECT_LE(p.x(), 1 + 1e-12);
    const bool inside = p.x() > 1e-9 && p.x() < 1 - 1e-9 && p.y() > 1e-9 && p.y() < 1 - 1e-9;
    for (Eigen::Index w = 0; inside && w < plate.V.rows(); ++w)
      on_truth_vertex += (plate.V.row(w) - p).norm() < 1e-9;
  }
  // Inside the border (whose vertices stay on the truth's border edges) hardly any of the
  // truth's 81 inner vertices is one of the scan's.
  EXPECT_LT(on_truth_vertex, 5);
  EXPECT_EQ(boundary_loop_count(s.scan), 1u);
}

TEST(ScanSimulation, RefiningARemeshGivesAboutTheSameEdgesOnTheSurface) {
  const Mesh sphere = make_icosphere(3, 1.0);
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.edge_length = 0.04;
  const SimulatedScan direct = simulate_scan(sphere.V, sphere.F, o);
  o.refine_levels = 1;
  const SimulatedScan refined = simulate_scan(sphere.V, sphere.F, o);
  const double a = edge_lengths(direct.scan).mean, b = edge_lengths(refined.scan).mean;
  EXPECT_NEAR(b / a, 1.0, 0.2);
  EXPECT_NEAR(double(refined.scan.F.rows()) / double(direct.scan.F.rows()), 1.0, 0.35);
  // Every vertex on the truth's (faceted) surface.
  const ScanSurface truth(sphere.V, sphere.F);
  EXPECT_LT(truth.closest_points(refined.scan.V).distances.maxCoeff(), 1e-9);
  EXPECT_LT(truth.closest_points(direct.scan.V).distances.maxCoeff(), 1e-6);
}

TEST(ScanSimulation, HolesAreBallsAroundTheScanVertexNearestTheirCentres) {
  const Mesh plate = make_grid(40, 40, false);
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.hole_centres.resize(2, 3);
  o.hole_centres << 0.5, 0.5, 0.3,  // above the plate: moves onto it
      3.0, 3.0, 0.0;                // far off the plate: a notch at its nearest corner
  o.hole_radii = Eigen::Vector2d(0.1, 0.05);
  const SimulatedScan s = simulate_scan(plate.V, plate.F, o);
  EXPECT_EQ(s.holes_punched, 2);
  EXPECT_EQ(s.covered.size(), plate.V.rows());  // covered is before the holes
  for (Eigen::Index v = 0; v < s.scan.V.rows(); ++v) {
    EXPECT_GE((s.scan.V.row(v) - Eigen::RowVector3d(0.5, 0.5, 0)).norm(), 0.1);
    EXPECT_GE((s.scan.V.row(v) - Eigen::RowVector3d(1, 1, 0)).norm(), 0.05);
  }
  EXPECT_EQ(boundary_loop_count(s.scan), 2u);
  // A hole of radius 0 removes nothing.
  o.hole_radii.setZero();
  EXPECT_EQ(simulate_scan(plate.V, plate.F, o).holes_punched, 0);
}

TEST(ScanSimulation, NoiseMovesVerticesAlongTheNormalWithTheGivenSpread) {
  const Mesh plate = make_grid(60, 60, false);
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.noise = 0.01;
  o.seed = 7;
  const SimulatedScan s = simulate_scan(plate.V, plate.F, o);
  const Eigen::VectorXd z = s.scan.V.col(2);
  const double mean = z.mean(), sd = std::sqrt((z.array() - mean).square().mean());
  EXPECT_NEAR(mean, 0.0, 0.001);
  EXPECT_NEAR(sd, 0.01, 0.0008);
  EXPECT_TRUE(s.scan.V.leftCols(2).isApprox(plate.V.leftCols(2)));  // along the normal only
  EXPECT_EQ(simulate_scan(plate.V, plate.F, o).scan.V, s.scan.V);   // the same seed, the same scan
  o.seed = 8;
  EXPECT_NE(simulate_scan(plate.V, plate.F, o).scan.V, s.scan.V);
}

TEST(ScanSimulation, ACloudIsUniformByAreaWithItsTrianglesNormals) {
  Mesh plate = make_grid(20, 20, false);
  plate.V.col(0) *= 2.0;  // 2 by 1
  ScanSimulationOptions o = one_sensor({0, 0, 1});
  o.cloud_points = 20000;
  o.noise = 0.002;
  const SimulatedScan s = simulate_scan(plate.V, plate.F, o);
  ASSERT_EQ(s.scan.V.rows(), 20000);
  ASSERT_EQ(s.scan.N.rows(), 20000);
  EXPECT_EQ(s.scan.F.rows(), 0);
  EXPECT_TRUE(s.scan.is_point_cloud());
  for (Eigen::Index i = 0; i < s.scan.N.rows(); ++i) EXPECT_NEAR(s.scan.N(i, 2), 1.0, 1e-12);
  const double left = (s.scan.V.col(0).array() < 0.5).cast<double>().mean();
  EXPECT_NEAR(left, 0.25, 0.015);  // a quarter of the area
  const double sd = std::sqrt(s.scan.V.col(2).array().square().mean());
  EXPECT_NEAR(sd, 0.002, 0.0002);
}

TEST(ScanSimulation, BadInputNamesWhatToFix) {
  const Mesh plate = make_grid(4, 4, true);
  const auto message = [&](const ScanSimulationOptions& o) {
    try {
      simulate_scan(plate.V, plate.F, o);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  ScanSimulationOptions o;
  o.sensor_directions = Eigen::MatrixXd(0, 3);
  EXPECT_NE(message(o).find("sensor_directions"), std::string::npos);
  o = {};
  o.sensor_directions.row(2).setZero();
  EXPECT_NE(message(o).find("row 2"), std::string::npos);
  o = {};
  o.crop_points = Eigen::MatrixXd::Zero(1, 3);
  EXPECT_NE(message(o).find("crop_points"), std::string::npos);
  o = {};
  o.hole_centres = Eigen::MatrixXd::Zero(2, 3);
  o.hole_radii = Eigen::VectorXd::Ones(1);
  EXPECT_NE(message(o).find("hole_radii"), std::string::npos);
  o = {};
  o.edge_length = -1;
  EXPECT_NE(message(o).find("edge_length"), std::string::npos);
  o = {};
  o.noise = std::nan("");
  EXPECT_NE(message(o).find("noise"), std::string::npos);
  o = {};
  o.cloud_points = -5;
  EXPECT_NE(message(o).find("cloud_points"), std::string::npos);
  o = {};
  o.refine_levels = 4;
  EXPECT_NE(message(o).find("refine_levels"), std::string::npos);
  o = {};
  o.max_incidence_deg = 0;
  EXPECT_NE(message(o).find("max_incidence_deg"), std::string::npos);
  EXPECT_THROW(simulate_scan(plate.V, Eigen::MatrixXi(0, 3)), InvalidInput);
  Mesh bad = plate;
  bad.F(0, 0) = 99;
  EXPECT_THROW(simulate_scan(bad.V, bad.F), InvalidInput);
}

TEST(IsotropicRemesh, RejectsWhatItCannotRemesh) {
  const Mesh plate = make_grid(4, 4, false);
  EXPECT_THROW(isotropic_remesh(plate.V, plate.F, 0.0, 3), InvalidInput);
  EXPECT_THROW(isotropic_remesh(plate.V, plate.F, 0.1, 0), InvalidInput);
  // Three triangles on one edge.
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_THROW(isotropic_remesh(V, F, 0.2, 1), InvalidInput);
  const Mesh out = isotropic_remesh(plate.V, plate.F, 0.1, 2);
  EXPECT_GT(out.F.rows(), plate.F.rows());
  EXPECT_EQ(out.F.cols(), 3);
}
