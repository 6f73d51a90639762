// Benchmark: `head-recon info` on a 1M-triangle binary PLY (target: under 2 s), with the
// same file read by OpenMesh and by Open3D in the same run as peers.
//   bench_info [triangles]     (default 1000000)
#include <sys/wait.h>
#include <unistd.h>

// GCC 12 flags OpenMesh's PropertyT<VectorT>::push_back, which appends a default-constructed
// (deliberately uninitialised) vector, once it is inlined here; the warning is about the
// library's header, not this program.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>
#include <open3d/utility/Logging.h>
#include <string>
#include <vector>

#include "head_recon/io.h"
#include "head_recon/mesh.h"
#include "head_recon/mesh_info.h"

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

template <typename F>
double best_of(int runs, F&& f) {
  double best = 1e300;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    best = std::min(best, seconds_since(start));
  }
  return best;
}

/// A bumpy latitude-longitude sphere with about `triangles` triangles.
head_recon::Mesh make_mesh(long triangles) {
  const int around = static_cast<int>(std::sqrt(triangles / 2.0) * 1.41);
  const int rings = static_cast<int>(triangles / (2.0 * around)) + 1;
  head_recon::Mesh m;
  m.V.resize(static_cast<Eigen::Index>(around) * (rings + 1), 3);
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i < around; ++i) {
      const double theta = M_PI * (0.02 + 0.96 * j / rings), phi = 2 * M_PI * i / around;
      const double r = 0.1 * (1 + 0.02 * std::sin(13 * phi) * std::sin(11 * theta));
      m.V.row(j * around + i) << r * std::sin(theta) * std::cos(phi), r * std::cos(theta),
          r * std::sin(theta) * std::sin(phi);
    }
  m.F.resize(2L * around * rings, 3);
  Eigen::Index f = 0;
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < around; ++i) {
      const int i1 = (i + 1) % around;
      const int a = j * around + i, b = j * around + i1, c = (j + 1) * around + i1, d = (j + 1) * around + i;
      m.F.row(f++) << a, c, b;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

std::string cli_path() {
  return (std::filesystem::canonical("/proc/self/exe").parent_path() / "head-recon").string();
}

}  // namespace

int main(int argc, char** argv) {
  const long triangles = argc > 1 ? std::atol(argv[1]) : 1000000;
  const std::string path = (std::filesystem::temp_directory_path() / "head_recon_bench_info.ply").string();
  const head_recon::Mesh mesh = make_mesh(triangles);
  head_recon::SaveOptions save;
  save.binary = true;
  save.single_precision = true;  // what scanners write
  head_recon::save_mesh(path, mesh, save);
  std::printf("file: %s, %ld vertices, %ld triangles, %.1f MB (binary PLY, float32)\n", path.c_str(),
              static_cast<long>(mesh.V.rows()), static_cast<long>(mesh.F.rows()),
              std::filesystem::file_size(path) / 1e6);

  const std::string cli = cli_path() + " info " + path + " > /dev/null";
  const int runs = 3;
  const double t_cli = best_of(runs, [&] {
    if (std::system(cli.c_str()) != 0) {
      std::fprintf(stderr, "head-recon info failed\n");
      std::exit(1);
    }
  });
  const double t_load = best_of(runs, [&] {
    const head_recon::Mesh m = head_recon::load_mesh(path);
    const head_recon::MeshInfo info = head_recon::mesh_info(m);
    if (info.n_faces != mesh.F.rows()) std::exit(1);
  });
  const double t_openmesh = best_of(runs, [&] {
    OpenMesh::TriMesh_ArrayKernelT<> m;
    OpenMesh::IO::Options opt = OpenMesh::IO::Options::Binary;
    if (!OpenMesh::IO::read_mesh(m, path, opt)) std::exit(1);
  });
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  const double t_open3d = best_of(runs, [&] {
    open3d::geometry::TriangleMesh m;
    if (!open3d::io::ReadTriangleMesh(path, m)) std::exit(1);
  });

  std::printf("\n%-44s %10s %10s\n", "what (best of 3)", "seconds", "vs CLI");
  std::printf("%-44s %10.3f %10s\n", "head-recon info (whole process)", t_cli, "1.00");
  std::printf("%-44s %10.3f %10.2f\n", "load_mesh + mesh_info (in process)", t_load, t_load / t_cli);
  std::printf("%-44s %10.3f %10.2f\n", "peer: OpenMesh read_mesh (load only)", t_openmesh, t_openmesh / t_cli);
  std::printf("%-44s %10.3f %10.2f\n", "peer: Open3D ReadTriangleMesh (load only)", t_open3d, t_open3d / t_cli);
  std::printf("\ntarget: head-recon info under 2 s -> %s (%.3f s)\n", t_cli < 2.0 ? "met" : "MISSED", t_cli);
  std::filesystem::remove(path);
  return 0;
}
