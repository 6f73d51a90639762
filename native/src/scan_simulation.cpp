#include "head_recon/scan_simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "disjoint_sets.h"
#include "head_recon/exceptions.h"
#include "head_recon/scan_surface.h"
#include "head_recon/subdivision.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

constexpr double kPi = 3.14159265358979323846;

// A uniform double in [0, 1) from 53 random bits, and a standard normal by Box-Muller: the
// same numbers for a seed on every standard library.
double unit_uniform(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

double standard_normal(std::mt19937_64& engine) {
  const double u = 1.0 - unit_uniform(engine);  // (0, 1]
  const double v = unit_uniform(engine);
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * v);
}

Eigen::RowVector3d direction(double yaw_deg, double pitch_deg) {
  const double a = yaw_deg * kPi / 180.0, b = pitch_deg * kPi / 180.0;
  return {std::sin(a) * std::cos(b), std::sin(b), std::cos(a) * std::cos(b)};
}

bool corners_kept(const Eigen::MatrixXi& F, Eigen::Index f, const std::vector<char>& keep) {
  for (int k = 0; k < face_size(F, f); ++k)
    if (!keep[static_cast<std::size_t>(F(f, k))]) return false;
  return true;
}

Eigen::MatrixXi rows_of(const Eigen::MatrixXi& F, const std::vector<Eigen::Index>& rows) {
  Eigen::MatrixXi out(static_cast<Eigen::Index>(rows.size()), F.cols());
  for (std::size_t i = 0; i < rows.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = F.row(rows[i]);
  return out;
}

// The faces of F all of whose corners are kept, minus the faces at non-manifold edges and at
// bow-tie vertices (more than two boundary edges), dropped until none is left; then the
// largest piece connected through shared vertices (ties: the one with the smallest vertex).
Eigen::MatrixXi manifold_piece(const Eigen::MatrixXi& F, Eigen::Index n_vertices,
                               const std::vector<char>& keep) {
  std::vector<Eigen::Index> rows;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (corners_kept(F, f, keep)) rows.push_back(f);
  for (;;) {
    const Eigen::MatrixXi G = rows_of(F, rows);
    const EdgeTopology topology = edge_topology(G, n_vertices);
    std::vector<int> boundary(static_cast<std::size_t>(n_vertices), 0);
    std::vector<char> bad_face(static_cast<std::size_t>(G.rows()), 0);
    for (Eigen::Index e = 0; e < topology.n_edges(); ++e) {
      const int count = topology.side_count(e);
      if (count == 1) {
        ++boundary[static_cast<std::size_t>(topology.ends(e, 0))];
        ++boundary[static_cast<std::size_t>(topology.ends(e, 1))];
      } else if (count > 2) {
        for (int s = topology.side_start[static_cast<std::size_t>(e)];
             s < topology.side_start[static_cast<std::size_t>(e) + 1]; ++s)
          bad_face[static_cast<std::size_t>(
              EdgeTopology::face_of_side(topology.sides[static_cast<std::size_t>(s)]))] = 1;
      }
    }
    std::vector<Eigen::Index> next;
    for (Eigen::Index f = 0; f < G.rows(); ++f) {
      bool ok = !bad_face[static_cast<std::size_t>(f)];
      for (int k = 0; ok && k < face_size(G, f); ++k)
        ok = boundary[static_cast<std::size_t>(G(f, k))] <= 2;
      if (ok) next.push_back(rows[static_cast<std::size_t>(f)]);
    }
    if (next.size() == rows.size()) break;
    rows = std::move(next);
  }
  DisjointSets sets(static_cast<std::size_t>(n_vertices));
  for (Eigen::Index f : rows)
    for (int k = 1; k < face_size(F, f); ++k)
      sets.unite(static_cast<std::uint32_t>(F(f, 0)), static_cast<std::uint32_t>(F(f, k)));
  std::map<std::uint32_t, Eigen::Index> faces_of_root;
  for (Eigen::Index f : rows) ++faces_of_root[sets.find(static_cast<std::uint32_t>(F(f, 0)))];
  std::uint32_t best = 0;
  Eigen::Index best_count = 0;
  for (const auto& [root, count] : faces_of_root)
    if (count > best_count) best = root, best_count = count;
  std::vector<Eigen::Index> piece;
  for (Eigen::Index f : rows)
    if (sets.find(static_cast<std::uint32_t>(F(f, 0))) == best) piece.push_back(f);
  return rows_of(F, piece);
}

// The mesh of the vertices the faces use, renumbered in order; `used` receives the old ids.
Mesh compact(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, std::vector<int>* used) {
  std::vector<int> new_id(static_cast<std::size_t>(V.rows()), -1);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k) new_id[static_cast<std::size_t>(F(f, k))] = 0;
  used->clear();
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (new_id[static_cast<std::size_t>(v)] == 0) {
      new_id[static_cast<std::size_t>(v)] = static_cast<int>(used->size());
      used->push_back(static_cast<int>(v));
    }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(used->size()), 3);
  for (std::size_t i = 0; i < used->size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = V.row((*used)[i]);
  m.F = F;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k) m.F(f, k) = new_id[static_cast<std::size_t>(F(f, k))];
  return m;
}

void check_options(const ScanSimulationOptions& o) {
  const auto finite = [](const auto& m) { return m.allFinite(); };
  if (o.sensor_directions.rows() == 0 || o.sensor_directions.cols() != 3 ||
      !finite(o.sensor_directions))
    throw InvalidInput("simulate_scan: sensor_directions must be #S by 3 finite rows, #S >= 1");
  for (Eigen::Index s = 0; s < o.sensor_directions.rows(); ++s)
    if (!(o.sensor_directions.row(s).norm() > 0))
      throw InvalidInput("simulate_scan: sensor_directions row " + std::to_string(s) + " is zero");
  if (!finite(o.rig_centre)) throw InvalidInput("simulate_scan: rig_centre must be finite");
  if (!(o.sensor_distance >= 0) || !std::isfinite(o.sensor_distance))
    throw InvalidInput("simulate_scan: sensor_distance must be >= 0 (0: infinitely far)");
  if (!(o.max_incidence_deg > 0 && o.max_incidence_deg <= 90))
    throw InvalidInput("simulate_scan: max_incidence_deg must be in (0, 90]");
  if (o.crop_points.cols() != 3 || o.crop_normals.cols() != 3 ||
      o.crop_points.rows() != o.crop_normals.rows() || !finite(o.crop_points) ||
      !finite(o.crop_normals))
    throw InvalidInput(
        "simulate_scan: crop_points and crop_normals must both be #C by 3 and finite");
  for (Eigen::Index c = 0; c < o.crop_normals.rows(); ++c)
    if (!(o.crop_normals.row(c).norm() > 0))
      throw InvalidInput("simulate_scan: crop_normals row " + std::to_string(c) + " is zero");
  if (o.hole_centres.cols() != 3 || o.hole_centres.rows() != o.hole_radii.size() ||
      !finite(o.hole_centres) || !finite(o.hole_radii) || (o.hole_radii.array() < 0).any())
    throw InvalidInput(
        "simulate_scan: hole_centres must be #H by 3 and hole_radii #H, finite, radii >= 0");
  if (!(o.edge_length >= 0) || !std::isfinite(o.edge_length))
    throw InvalidInput("simulate_scan: edge_length must be >= 0 (0: the truth's faces)");
  if (o.remesh_iterations < 1) throw InvalidInput("simulate_scan: remesh_iterations must be >= 1");
  if (o.refine_levels < 0 || o.refine_levels > 3)
    throw InvalidInput("simulate_scan: refine_levels must be in [0, 3]");
  if (!(o.noise >= 0) || !std::isfinite(o.noise))
    throw InvalidInput("simulate_scan: noise must be >= 0");
  if (o.cloud_points < 0) throw InvalidInput("simulate_scan: cloud_points must be >= 0");
}

// #V: 1 where some sensor sees the vertex (see ScanSimulationOptions), among `candidates`.
std::vector<char> visible(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                          const std::vector<char>& candidates, const ScanSimulationOptions& o) {
  const ScanSurface surface(V, F, SurfaceBuild::few_queries);
  const Eigen::MatrixXd normals = vertex_normals(V, F);
  const double min_cos = std::cos(o.max_incidence_deg * kPi / 180.0);
  // Rays start a hair off the vertex so its own faces do not stop them.
  const double t_min = 1e-5 * surface.bounds().diagonal().norm();
  std::vector<char> seen(static_cast<std::size_t>(V.rows()), 0);
  for (Eigen::Index s = 0; s < o.sensor_directions.rows(); ++s) {
    const Eigen::RowVector3d u = o.sensor_directions.row(s).normalized();
    const Eigen::RowVector3d sensor = o.rig_centre.transpose() + o.sensor_distance * u;
    std::vector<Eigen::Index> rays;
    std::vector<Eigen::RowVector3d> towards;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      if (!candidates[static_cast<std::size_t>(v)] || seen[static_cast<std::size_t>(v)]) continue;
      const Eigen::RowVector3d d = o.sensor_distance > 0 ? (sensor - V.row(v)).eval() : u;
      if (!(d.norm() > 0) || normals.row(v).dot(d.normalized()) <= min_cos) continue;
      rays.push_back(v);
      towards.push_back(d);
    }
    const Eigen::Index n = static_cast<Eigen::Index>(rays.size());
    if (n == 0) continue;
    Eigen::MatrixXd origins(n, 3), directions(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      origins.row(i) = V.row(rays[static_cast<std::size_t>(i)]);
      directions.row(i) = towards[static_cast<std::size_t>(i)].normalized();
    }
    const RayHits hits = surface.cast_rays(origins, directions, t_min);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double reach = o.sensor_distance > 0 ? towards[static_cast<std::size_t>(i)].norm()
                                                 : std::numeric_limits<double>::infinity();
      if (!hits.hit[i] || hits.distances[i] >= reach)
        seen[static_cast<std::size_t>(rays[static_cast<std::size_t>(i)])] = 1;
    }
  }
  return seen;
}

}  // namespace

Eigen::MatrixXd scan_rig(ScanRig rig) {
  std::vector<std::pair<double, double>> yaw_pitch = {{0, 0}, {35, 0}, {-35, 0}, {0, 25}, {0, -25}};
  if (rig == ScanRig::ear_to_ear) {
    for (const auto& extra : std::vector<std::pair<double, double>>{
             {60, 0}, {-60, 0}, {85, 0}, {-85, 0}, {50, -40}, {-50, -40}, {0, -55}})
      yaw_pitch.push_back(extra);
  }
  Eigen::MatrixXd D(static_cast<Eigen::Index>(yaw_pitch.size()), 3);
  for (std::size_t i = 0; i < yaw_pitch.size(); ++i)
    D.row(static_cast<Eigen::Index>(i)) = direction(yaw_pitch[i].first, yaw_pitch[i].second);
  return D;
}

SimulatedScan simulate_scan(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const ScanSimulationOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  Mesh head;
  head.V = V;
  head.F = F;
  validate_mesh(head, "simulate_scan: head");
  if (F.rows() == 0) throw InvalidInput("simulate_scan: the head has no faces");
  check_options(options);
  SimulatedScan out;

  // Coverage: the crop planes, then what the rig sees.
  std::vector<char> keep(static_cast<std::size_t>(V.rows()), 1);
  for (Eigen::Index c = 0; c < options.crop_points.rows(); ++c) {
    const Eigen::RowVector3d p = options.crop_points.row(c), n = options.crop_normals.row(c);
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if ((V.row(v) - p).dot(n) < 0) keep[static_cast<std::size_t>(v)] = 0;
  }
  const std::vector<char> seen = visible(V, F, keep, options);
  out.seen_vertices = std::count(seen.begin(), seen.end(), 1);
  const Eigen::MatrixXi covered_F = manifold_piece(F, V.rows(), seen);
  if (covered_F.rows() == 0)
    throw InvalidInput("simulate_scan: no face of the head is seen inside the crop planes");
  std::vector<int> covered;
  Mesh scan = compact(V, covered_F, &covered);
  out.covered =
      Eigen::Map<const Eigen::VectorXi>(covered.data(), static_cast<Eigen::Index>(covered.size()));

  // The scan's own tessellation.
  if (options.edge_length > 0) {
    const auto remesh_start = Clock::now();
    Mesh remeshed =
        isotropic_remesh(scan.V, scan.F, std::ldexp(options.edge_length, options.refine_levels),
                         options.remesh_iterations);
    out.remesh_seconds = std::chrono::duration<double>(Clock::now() - remesh_start).count();
    if (options.refine_levels > 0) {
      SubdivideOptions levels;
      levels.levels = options.refine_levels;
      remeshed = loop_subdivide(remeshed, levels).mesh;
      remeshed.N.resize(0, 3);
      const ScanSurface covered_surface(scan.V, scan.F);
      remeshed.V = covered_surface.closest_points(remeshed.V).points;
    }
    scan = std::move(remeshed);
  }

  // Holes: balls around the scan vertex nearest each centre.
  if (options.hole_centres.rows() > 0) {
    std::vector<char> kept(static_cast<std::size_t>(scan.V.rows()), 1);
    for (Eigen::Index h = 0; h < options.hole_centres.rows(); ++h) {
      Eigen::Index nearest = 0;
      (scan.V.rowwise() - options.hole_centres.row(h)).rowwise().squaredNorm().minCoeff(&nearest);
      const Eigen::RowVector3d centre = scan.V.row(nearest);
      const double r2 = options.hole_radii[h] * options.hole_radii[h];
      bool punched = false;
      for (Eigen::Index v = 0; v < scan.V.rows(); ++v)
        if ((scan.V.row(v) - centre).squaredNorm() < r2) {
          punched = punched || kept[static_cast<std::size_t>(v)];
          kept[static_cast<std::size_t>(v)] = 0;
        }
      out.holes_punched += punched;
    }
    const Eigen::MatrixXi holed = manifold_piece(scan.F, scan.V.rows(), kept);
    if (holed.rows() == 0) throw InvalidInput("simulate_scan: the holes leave nothing of the scan");
    std::vector<int> used;
    scan = compact(scan.V, holed, &used);
  }

  // Noise along the normals; a cloud samples the holed surface and moves each point.
  std::mt19937_64 engine(options.seed);
  if (options.cloud_points == 0) {
    if (options.noise > 0) {
      const Eigen::MatrixXd normals = vertex_normals(scan.V, scan.F);
      for (Eigen::Index v = 0; v < scan.V.rows(); ++v)
        scan.V.row(v) += options.noise * standard_normal(engine) * normals.row(v);
    }
  } else {
    const Eigen::MatrixXi T = triangulate(scan.F);
    std::vector<double> cumulative(static_cast<std::size_t>(T.rows()));
    Eigen::MatrixXd face_normal(T.rows(), 3);
    double total = 0;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      const Eigen::RowVector3d a = scan.V.row(T(t, 0)), b = scan.V.row(T(t, 1)),
                               c = scan.V.row(T(t, 2));
      const Eigen::RowVector3d n = (b - a).cross(c - a);
      total += 0.5 * n.norm();
      cumulative[static_cast<std::size_t>(t)] = total;
      face_normal.row(t) = n.norm() > 0 ? (n / n.norm()).eval() : Eigen::RowVector3d::Zero();
    }
    if (!(total > 0)) throw InvalidInput("simulate_scan: the scan has no area to sample");
    Mesh cloud;
    cloud.V.resize(options.cloud_points, 3);
    cloud.N.resize(options.cloud_points, 3);
    cloud.F.resize(0, 3);
    for (Eigen::Index i = 0; i < options.cloud_points; ++i) {
      const auto it =
          std::upper_bound(cumulative.begin(), cumulative.end(), unit_uniform(engine) * total);
      const Eigen::Index t = std::min<Eigen::Index>(it - cumulative.begin(), T.rows() - 1);
      const double r = std::sqrt(unit_uniform(engine)), s = unit_uniform(engine);
      const Eigen::RowVector3d p = (1 - r) * scan.V.row(T(t, 0)) +
                                   r * (1 - s) * scan.V.row(T(t, 1)) + r * s * scan.V.row(T(t, 2));
      cloud.V.row(i) = p + options.noise * standard_normal(engine) * face_normal.row(t);
      cloud.N.row(i) = face_normal.row(t);
    }
    scan = std::move(cloud);
  }
  out.scan = std::move(scan);
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace head_recon
