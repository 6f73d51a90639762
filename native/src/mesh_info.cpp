#include "head_recon/mesh_info.h"

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "disjoint_sets.h"
#include "head_recon/topology.h"

namespace head_recon {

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
  const EdgeTopology topology = edge_topology(F, mesh.V.rows());
  // Corners are numbered as sides are: corner k of face f is 4 f + k, so the side from
  // corner c has the id c.
  auto vertex_at = [&](std::uint32_t corner) { return F(corner / 4, corner % 4); };

  std::vector<char> used(nv, 0);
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
    }
    if (degenerate) ++info.degenerate_faces;
  }

  // Corners around a vertex that share a manifold edge belong to one fan.
  DisjointSets fans(4 * nf);
  DisjointSets boundaries(nv);
  std::vector<char> on_boundary(nv, 0), on_non_manifold_edge(nv, 0);
  const auto to_corner = [&](int side) {
    const int f = EdgeTopology::face_of_side(side), k = EdgeTopology::corner_of_side(side);
    return static_cast<std::uint32_t>(4 * f + (k + 1) % face_size(F, f));
  };
  info.n_edges = topology.n_edges();
  for (Eigen::Index e = 0; e < topology.n_edges(); ++e) {
    const auto lo = static_cast<std::uint32_t>(topology.ends(e, 0));
    const auto hi = static_cast<std::uint32_t>(topology.ends(e, 1));
    const int faces = topology.side_count(e);
    if (faces == 1) {
      ++info.boundary_edges;
      boundaries.unite(lo, hi);
      on_boundary[lo] = on_boundary[hi] = 1;
    } else if (faces == 2) {
      const auto first = static_cast<size_t>(topology.side_start[static_cast<size_t>(e)]);
      const int p = topology.sides[first], q = topology.sides[first + 1];
      // Match corners by vertex, so inconsistently oriented neighbours still join.
      const auto p_from = static_cast<std::uint32_t>(p), q_from = static_cast<std::uint32_t>(q);
      const bool same_direction = vertex_at(p_from) == vertex_at(q_from);
      fans.unite(p_from, same_direction ? q_from : to_corner(q));
      fans.unite(to_corner(p), same_direction ? to_corner(q) : q_from);
    } else {
      ++info.non_manifold_edges;
      on_non_manifold_edge[lo] = on_non_manifold_edge[hi] = 1;
    }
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
