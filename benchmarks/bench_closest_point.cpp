// Closest-point distances of 1M points near a ~300k-triangle surface: head_recon's
// ScanSurface against Open3D's RaycastingScene on the same data, in the same run.
//
//   bench_closest_point [queries] [rings]
//
// Prints BVH build seconds, query seconds and queries per second for both, their ratio,
// and the largest disagreement between the two distance sets.

#include <open3d/core/Tensor.h>
#include <open3d/t/geometry/RaycastingScene.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include "head_recon/distance.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/scan_surface.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Processor seconds of all threads of the process: on a busy machine a steadier figure
// than wall-clock time.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

// A head-sized bumpy ellipsoid (units: mm): `rings` latitude rings of 2*rings vertices,
// about 4 * rings^2 triangles, with a smooth bump field so no two triangles are alike.
head_recon::Mesh bumpy_ellipsoid(int rings) {
  const int around = 2 * rings;
  head_recon::Mesh m;
  m.V.resize(static_cast<Eigen::Index>(around) * (rings - 1) + 2, 3);
  auto radius_scale = [](double theta, double phi) {
    return 1.0 + 0.04 * std::sin(7 * theta) * std::cos(5 * phi) +
           0.015 * std::sin(23 * theta + 1.1) * std::sin(19 * phi);
  };
  for (int j = 1; j < rings; ++j) {
    const double theta = M_PI * j / rings;
    for (int i = 0; i < around; ++i) {
      const double phi = 2 * M_PI * i / around;
      const double s = radius_scale(theta, phi);
      m.V.row((j - 1) * around + i) << 80 * s * std::sin(theta) * std::cos(phi),
          110 * s * std::cos(theta), 95 * s * std::sin(theta) * std::sin(phi);
    }
  }
  const int top = around * (rings - 1), bottom = top + 1;
  m.V.row(top) << 0, 110 * radius_scale(0, 0), 0;
  m.V.row(bottom) << 0, -110 * radius_scale(M_PI, 0), 0;
  std::vector<Eigen::Vector3i> faces;
  for (int i = 0; i < around; ++i) {
    const int i1 = (i + 1) % around;
    faces.emplace_back(top, i1, i);
    for (int j = 0; j + 2 < rings; ++j) {
      const int p = j * around + i, q = j * around + i1;
      faces.emplace_back(p, q, q + around);
      faces.emplace_back(p, q + around, p + around);
    }
    faces.emplace_back(bottom, (rings - 2) * around + i, (rings - 2) * around + i1);
  }
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    m.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  const Eigen::Index n_queries = argc > 1 ? std::atol(argv[1]) : 1000000;
  const int rings = argc > 2 ? std::atoi(argv[2]) : 274;

  const head_recon::Mesh mesh = bumpy_ellipsoid(rings);
  // Points near the surface, as a scan lies near a fitted head: surface samples moved off
  // it by a normal distribution of 3 mm.
  Eigen::MatrixXd Q = head_recon::sample_surface(mesh, n_queries, 42);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> offset(0.0, 3.0);
  for (Eigen::Index q = 0; q < Q.rows(); ++q) {
    for (int k = 0; k < 3; ++k) Q(q, k) += offset(rng);
  }
  std::printf("mesh: %lld vertices, %lld triangles; %lld query points; %u threads\n",
              static_cast<long long>(mesh.V.rows()), static_cast<long long>(mesh.F.rows()),
              static_cast<long long>(n_queries), head_recon::worker_count());

  // --- head_recon ---
  auto start = Clock::now();
  const head_recon::ScanSurface surface(mesh.V, mesh.F);
  const double ours_build = seconds_since(start);
  start = Clock::now();
  double cpu_start = cpu_seconds();
  const head_recon::ClosestPoints ours = surface.closest_points(Q);
  const double ours_query = seconds_since(start);
  const double ours_cpu = cpu_seconds() - cpu_start;

  // --- Open3D RaycastingScene (float32, Embree underneath) ---
  namespace core = open3d::core;
  std::vector<float> vertices(static_cast<std::size_t>(mesh.V.size()));
  std::vector<uint32_t> triangles(static_cast<std::size_t>(mesh.F.size()));
  std::vector<float> points(static_cast<std::size_t>(Q.size()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) vertices[3 * v + k] = static_cast<float>(mesh.V(v, k));
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) triangles[3 * f + k] = static_cast<uint32_t>(mesh.F(f, k));
  }
  for (Eigen::Index q = 0; q < Q.rows(); ++q) {
    for (int k = 0; k < 3; ++k) points[3 * q + k] = static_cast<float>(Q(q, k));
  }
  const core::Tensor peer_vertices(vertices, {mesh.V.rows(), 3}, core::Float32);
  const core::Tensor peer_triangles(triangles, {mesh.F.rows(), 3}, core::UInt32);
  const core::Tensor peer_points(points, {Q.rows(), 3}, core::Float32);
  const core::Tensor one_point(std::vector<float>{0, 0, 0}, {1, 3}, core::Float32);

  start = Clock::now();
  open3d::t::geometry::RaycastingScene scene;
  scene.AddTriangles(peer_vertices, peer_triangles);
  scene.ComputeDistance(one_point);  // the scene is committed on its first query
  const double peer_build = seconds_since(start);
  start = Clock::now();
  cpu_start = cpu_seconds();
  const core::Tensor peer_distance = scene.ComputeDistance(peer_points);
  const double peer_query = seconds_since(start);
  const double peer_cpu = cpu_seconds() - cpu_start;
  start = Clock::now();
  cpu_start = cpu_seconds();
  const auto peer_closest = scene.ComputeClosestPoints(peer_points);
  const double peer_closest_query = seconds_since(start);
  const double peer_closest_cpu = cpu_seconds() - cpu_start;

  const float* peer_d = peer_distance.GetDataPtr<float>();
  double max_disagreement = 0;
  for (Eigen::Index q = 0; q < Q.rows(); ++q) {
    max_disagreement = std::max(max_disagreement, std::abs(ours.distances[q] - peer_d[q]));
  }

  const double n = static_cast<double>(n_queries);
  std::printf("%-44s %8s %8s %8s %12s\n", "", "build s", "query s", "cpu s", "queries/s");
  std::printf("%-44s %8.3f %8.3f %8.3f %12.0f\n", "head_recon ScanSurface::closest_points",
              ours_build, ours_query, ours_cpu, n / ours_query);
  std::printf("%-44s %8.3f %8.3f %8.3f %12.0f\n", "Open3D RaycastingScene::ComputeDistance",
              peer_build, peer_query, peer_cpu, n / peer_query);
  std::printf("%-44s %8s %8.3f %8.3f %12.0f\n", "Open3D RaycastingScene::ComputeClosestPoints", "",
              peer_closest_query, peer_closest_cpu, n / peer_closest_query);
  std::printf(
      "query time ratio head_recon / Open3D: %.2f (ComputeDistance), %.2f "
      "(ComputeClosestPoints); cpu ratio %.2f; build ratio %.2f\n",
      ours_query / peer_query, ours_query / peer_closest_query, ours_cpu / peer_cpu,
      ours_build / peer_build);
  std::printf("largest |distance difference|: %.3g (Open3D works in float32)\n", max_disagreement);
  std::printf("mean distance %.4f, misses %lld\n", ours.distances.mean(),
              static_cast<long long>((ours.triangles.array() < 0).count()));
  return peer_closest.count("points") == 1 ? 0 : 1;
}
