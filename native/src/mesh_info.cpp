#include "head_recon/mesh_info.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <numeric>
#include <vector>

#include "disjoint_sets.h"

namespace head_recon {

namespace {

// One side of an edge: the face corners it runs from and to (corner = 4 * face + slot).
struct HalfEdge {
  std::uint64_t key;  // smaller vertex in the high 32 bits, larger in the low 32
  std::uint32_t from_corner;
  std::uint32_t to_corner;
};

}  // namespace

MeshInfo mesh_info(const Mesh& mesh) {
  validate_mesh(mesh, "mesh");
  const Eigen::MatrixXi& F = mesh.F;
  MeshInfo info;
  info.n_vertices = mesh.V.rows();
  info.n_faces = F.rows();
  info.is_point_cloud = mesh.is_point_cloud();
  info.bbox_min = mesh.V.colwise().minCoeff().transpose();
  info.bbox_max = mesh.V.colwise().maxCoeff().transpose();

  const size_t nv = static_cast<size_t>(mesh.V.rows());
  const size_t nf = static_cast<size_t>(F.rows());
  auto vertex_at = [&](std::uint32_t corner) { return F(corner / 4, corner % 4); };

  std::vector<char> used(nv, 0);
  std::vector<HalfEdge> half_edges;
  half_edges.reserve(4 * nf);
  DisjointSets face_components(nv);
  for (size_t f = 0; f < nf; ++f) {
    const Eigen::Index row = static_cast<Eigen::Index>(f);
    const int n = face_size(F, row);
    (n == 4 ? info.n_quads : info.n_triangles) += 1;
    bool degenerate = false;
    for (int k = 0; k < n; ++k) {
      const int a = F(row, k), b = F(row, (k + 1) % n);
      used[static_cast<size_t>(a)] = 1;
      for (int j = k + 1; j < n; ++j) degenerate = degenerate || F(row, j) == a;
      face_components.unite(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b));
      if (a == b) continue;  // no edge between a vertex and itself
      const std::uint64_t lo = static_cast<std::uint64_t>(std::min(a, b)),
                          hi = static_cast<std::uint64_t>(std::max(a, b));
      half_edges.push_back({(lo << 32) | hi, static_cast<std::uint32_t>(4 * f + k),
                            static_cast<std::uint32_t>(4 * f + (k + 1) % n)});
    }
    if (degenerate) ++info.degenerate_faces;
  }
  // Group equal keys: bucket by the smaller vertex (counting sort), then order each small
  // bucket by the key.
  {
    std::vector<size_t> start(nv + 1, 0);
    for (const HalfEdge& h : half_edges) ++start[(h.key >> 32) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<HalfEdge> sorted(half_edges.size());
    std::vector<size_t> next(start.begin(), start.end() - 1);
    for (const HalfEdge& h : half_edges) sorted[next[h.key >> 32]++] = h;
    for (size_t v = 0; v < nv; ++v) {
      std::sort(sorted.begin() + static_cast<std::ptrdiff_t>(start[v]),
                sorted.begin() + static_cast<std::ptrdiff_t>(start[v + 1]),
                [](const HalfEdge& x, const HalfEdge& y) { return x.key < y.key; });
    }
    half_edges.swap(sorted);
  }

  // Corners around a vertex that share a manifold edge belong to one fan.
  DisjointSets fans(4 * nf);
  DisjointSets boundaries(nv);
  std::vector<char> on_boundary(nv, 0), on_non_manifold_edge(nv, 0);
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i + 1;
    while (j < half_edges.size() && half_edges[j].key == half_edges[i].key) ++j;
    const size_t faces = j - i;
    const auto lo = static_cast<std::uint32_t>(half_edges[i].key >> 32);
    const auto hi = static_cast<std::uint32_t>(half_edges[i].key & 0xffffffffu);
    ++info.n_edges;
    if (faces == 1) {
      ++info.boundary_edges;
      boundaries.unite(lo, hi);
      on_boundary[lo] = on_boundary[hi] = 1;
    } else if (faces == 2) {
      const HalfEdge& p = half_edges[i];
      const HalfEdge& q = half_edges[i + 1];
      // Match corners by vertex, so inconsistently oriented neighbours still join.
      const bool same_direction = vertex_at(p.from_corner) == vertex_at(q.from_corner);
      fans.unite(p.from_corner, same_direction ? q.from_corner : q.to_corner);
      fans.unite(p.to_corner, same_direction ? q.to_corner : q.from_corner);
    } else {
      ++info.non_manifold_edges;
      on_non_manifold_edge[lo] = on_non_manifold_edge[hi] = 1;
    }
    i = j;
  }

  // A vertex is manifold when all its corners are in one fan.
  std::vector<std::uint32_t> fan_of(nv, UINT32_MAX);
  std::vector<char> pinched(nv, 0);
  for (size_t f = 0; f < nf; ++f) {
    const int n = face_size(F, static_cast<Eigen::Index>(f));
    for (int k = 0; k < n; ++k) {
      const auto corner = static_cast<std::uint32_t>(4 * f + k);
      const auto v = static_cast<size_t>(vertex_at(corner));
      const std::uint32_t fan = fans.find(corner);
      if (fan_of[v] == UINT32_MAX)
        fan_of[v] = fan;
      else if (fan_of[v] != fan)
        pinched[v] = 1;
    }
  }

  for (size_t v = 0; v < nv; ++v) {
    const auto id = static_cast<std::uint32_t>(v);
    if (!used[v]) {
      ++info.isolated_vertices;
      continue;
    }
    if (pinched[v] || on_non_manifold_edge[v]) ++info.non_manifold_vertices;
    if (face_components.find(id) == id) ++info.components;
    if (on_boundary[v] && boundaries.find(id) == id) ++info.boundary_loops;
  }
  info.euler_characteristic = info.n_vertices - info.n_edges + info.n_faces;
  return info;
}

std::string mesh_info_json(const MeshInfo& info, int indent) {
  const auto point = [](const Eigen::Vector3d& p) {
    return nlohmann::ordered_json::array({p.x(), p.y(), p.z()});
  };
  const nlohmann::ordered_json j = {{"n_vertices", info.n_vertices},
                                    {"n_faces", info.n_faces},
                                    {"n_triangles", info.n_triangles},
                                    {"n_quads", info.n_quads},
                                    {"n_edges", info.n_edges},
                                    {"bbox_min", point(info.bbox_min)},
                                    {"bbox_max", point(info.bbox_max)},
                                    {"boundary_edges", info.boundary_edges},
                                    {"boundary_loops", info.boundary_loops},
                                    {"non_manifold_edges", info.non_manifold_edges},
                                    {"non_manifold_vertices", info.non_manifold_vertices},
                                    {"isolated_vertices", info.isolated_vertices},
                                    {"degenerate_faces", info.degenerate_faces},
                                    {"components", info.components},
                                    {"euler_characteristic", info.euler_characteristic},
                                    {"is_point_cloud", info.is_point_cloud}};
  return j.dump(indent);
}

}  // namespace head_recon
