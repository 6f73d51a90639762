#include "head_recon/topology.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"

namespace head_recon {

namespace {

using Eigen::Index;

void check_faces(const Eigen::MatrixXi& F, Index vertex_count, const char* what) {
  if (F.rows() == 0) return;
  if (F.cols() != 3 && F.cols() != 4)
    throw InvalidInput(std::string(what) + ": faces must have 3 or 4 columns, got " +
                       std::to_string(F.cols()));
  for (Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k)
      if (F(f, k) < 0 || F(f, k) >= vertex_count)
        throw InvalidInput(std::string(what) + ": face " + std::to_string(f) +
                           " refers to vertex " + std::to_string(F(f, k)) + ", outside 0.." +
                           std::to_string(vertex_count - 1));
  }
}

}  // namespace

EdgeTopology edge_topology(const Eigen::MatrixXi& F, Index vertex_count) {
  check_faces(F, vertex_count, "edge_topology");
  EdgeTopology topology;
  const Index faces = F.rows();
  const std::size_t nv = static_cast<std::size_t>(vertex_count);
  topology.side_edge = Eigen::MatrixXi::Constant(faces, faces > 0 ? F.cols() : 3, -1);

  // The sides bucketed by their smaller vertex (a counting sort), in side order.
  std::vector<int> start(nv + 1, 0);
  for (Index f = 0; f < faces; ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      if (a != b) ++start[static_cast<std::size_t>(std::min(a, b)) + 1];
    }
  }
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  // Each entry: the larger vertex in the high 32 bits, the side id in the low 32, so that
  // sorting a bucket orders it by the larger vertex and then by side.
  std::vector<std::uint64_t> bucket(static_cast<std::size_t>(start.back()));
  {
    std::vector<int> next(start.begin(), start.end() - 1);
    for (Index f = 0; f < faces; ++f) {
      const int n = face_size(F, f);
      for (int k = 0; k < n; ++k) {
        const int a = F(f, k), b = F(f, (k + 1) % n);
        if (a == b) continue;
        const auto side = static_cast<std::uint64_t>(4 * f + k);
        bucket[static_cast<std::size_t>(next[static_cast<std::size_t>(std::min(a, b))]++)] =
            (static_cast<std::uint64_t>(std::max(a, b)) << 32) | side;
      }
    }
  }
  for (std::size_t v = 0; v < nv; ++v)
    std::sort(bucket.begin() + start[v], bucket.begin() + start[v + 1]);

  // Runs of equal keys are the edges, numbered in bucket order.
  const std::size_t sides = bucket.size();
  topology.sides.resize(sides);
  topology.side_start.reserve(sides / 2 + 1);
  topology.vertex_start.assign(nv + 1, 0);
  std::vector<int> larger;
  larger.reserve(sides / 2 + 1);
  for (std::size_t v = 0; v < nv; ++v) {
    for (int i = start[v]; i < start[v + 1]; ++i) {
      const std::uint64_t entry = bucket[static_cast<std::size_t>(i)];
      const auto hi = static_cast<int>(entry >> 32);
      if (i == start[v] || hi != larger.back()) {
        topology.side_start.push_back(i);
        larger.push_back(hi);
      }
      const auto side = static_cast<int>(entry & 0xffffffffu);
      topology.sides[static_cast<std::size_t>(i)] = side;
      topology.side_edge(side / 4, side % 4) = static_cast<int>(larger.size()) - 1;
    }
    topology.vertex_start[v + 1] = static_cast<int>(larger.size());
  }
  topology.side_start.push_back(static_cast<int>(sides));
  const Index edges = static_cast<Index>(larger.size());
  topology.ends.resize(edges, 2);
  for (std::size_t v = 0; v < nv; ++v)
    for (int e = topology.vertex_start[v]; e < topology.vertex_start[v + 1]; ++e)
      topology.ends(e, 0) = static_cast<int>(v);
  topology.ends.col(1) = Eigen::Map<const Eigen::VectorXi>(larger.data(), edges);
  return topology;
}

int find_edge(const EdgeTopology& topology, int a, int b) {
  const int lo = std::min(a, b), hi = std::max(a, b);
  if (lo < 0 || static_cast<std::size_t>(hi) + 1 >= topology.vertex_start.size() || lo == hi)
    return -1;
  const int* larger = topology.ends.col(1).data();
  const int* first = larger + topology.vertex_start[static_cast<std::size_t>(lo)];
  const int* last = larger + topology.vertex_start[static_cast<std::size_t>(lo) + 1];
  const int* it = std::lower_bound(first, last, hi);
  return (it != last && *it == hi) ? static_cast<int>(it - larger) : -1;
}

int find_side(const EdgeTopology& topology, const Eigen::MatrixXi& F, int a, int b) {
  const int e = find_edge(topology, a, b);
  if (e < 0) return -1;
  for (int i = topology.side_start[static_cast<std::size_t>(e)];
       i < topology.side_start[static_cast<std::size_t>(e) + 1]; ++i) {
    const int side = topology.sides[static_cast<std::size_t>(i)];
    if (F(EdgeTopology::face_of_side(side), EdgeTopology::corner_of_side(side)) == a) return side;
  }
  return -1;
}

bool has_repeated_side(const EdgeTopology& topology, const Eigen::MatrixXi& F) {
  for (Index e = 0; e < topology.n_edges(); ++e) {
    const int first = topology.side_start[static_cast<std::size_t>(e)];
    const int last = topology.side_start[static_cast<std::size_t>(e) + 1];
    int from_smaller = 0;  // sides that start at the smaller vertex
    for (int i = first; i < last; ++i) {
      const int side = topology.sides[static_cast<std::size_t>(i)];
      from_smaller += F(EdgeTopology::face_of_side(side), EdgeTopology::corner_of_side(side)) ==
                      topology.ends(e, 0);
    }
    if (from_smaller > 1 || last - first - from_smaller > 1) return true;
  }
  return false;
}

FaceOrientation consistent_orientation(const Eigen::MatrixXi& F, const EdgeTopology& topology) {
  FaceOrientation o;
  o.flip = Eigen::VectorXi::Zero(F.rows());
  o.piece = Eigen::VectorXi::Constant(F.rows(), -1);
  std::vector<int> queue;
  for (Index seed = 0; seed < F.rows(); ++seed) {
    if (o.piece(seed) >= 0) continue;
    o.piece(seed) = o.n_pieces;
    queue.assign(1, static_cast<int>(seed));
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int f = queue[q];
      for (int k = 0; k < F.cols(); ++k) {
        const int e = topology.side_edge(f, k);
        if (e < 0 || topology.side_count(e) != 2) continue;
        const int* sides = topology.sides.data() + topology.side_start[static_cast<std::size_t>(e)];
        const int other = sides[0] / 4 == f && sides[0] % 4 == k ? sides[1] : sides[0];
        const int g = EdgeTopology::face_of_side(other);
        if (g == f || o.piece(g) >= 0) continue;
        // Two sides running the same way (both from the same vertex) mean opposite windings.
        const bool same_way = F(f, k) == F(g, EdgeTopology::corner_of_side(other));
        o.flip(g) = same_way ? 1 - o.flip(f) : o.flip(f);
        o.piece(g) = o.n_pieces;
        queue.push_back(g);
      }
    }
    ++o.n_pieces;
  }
  return o;
}

std::vector<int> boundary_edges(const EdgeTopology& topology) {
  std::vector<int> edges;
  for (Index e = 0; e < topology.n_edges(); ++e)
    if (topology.side_count(e) == 1) edges.push_back(static_cast<int>(e));
  return edges;
}

std::vector<BoundaryLoop> boundary_loops(const Eigen::MatrixXi& F, const EdgeTopology& topology) {
  struct Open {
    int from, to, face;
  };
  std::vector<Open> open;
  for (const int e : boundary_edges(topology)) {
    const int side =
        topology.sides[static_cast<std::size_t>(topology.side_start[static_cast<std::size_t>(e)])];
    const int f = EdgeTopology::face_of_side(side), k = EdgeTopology::corner_of_side(side);
    open.push_back({F(f, k), F(f, (k + 1) % face_size(F, f)), f});
  }
  std::sort(open.begin(), open.end(), [](const Open& x, const Open& y) {
    return x.from != y.from ? x.from < y.from : x.to < y.to;
  });
  // The open sides from v are open[out_begin(v)] .. (contiguous after the sort); a vertex's
  // incoming sides are only counted.
  const std::size_t nv = topology.vertex_start.size() - 1;
  std::vector<int> out_start(nv + 1, 0), incoming(nv, 0);
  for (const Open& o : open) {
    ++out_start[static_cast<std::size_t>(o.from) + 1];
    ++incoming[static_cast<std::size_t>(o.to)];
  }
  for (std::size_t v = 0; v < nv; ++v) out_start[v + 1] += out_start[v];

  std::vector<BoundaryLoop> loops;
  std::vector<char> used(open.size(), 0);
  for (std::size_t first = 0; first < open.size(); ++first) {
    if (used[first]) continue;
    BoundaryLoop loop;
    std::size_t e = first;
    for (;;) {
      used[e] = 1;
      loop.vertices.push_back(open[e].from);
      loop.faces.push_back(open[e].face);
      const auto v = static_cast<std::size_t>(open[e].to);
      loop.end = open[e].to;
      const int out_begin = out_start[v], out_end = out_start[v + 1];
      if (out_end - out_begin != 1 || incoming[v] != 1) loop.manifold = false;
      if (static_cast<int>(v) == open[first].from) break;  // first is among v's sides
      int next = out_begin;
      while (next < out_end && used[static_cast<std::size_t>(next)]) ++next;
      if (next == out_end) {
        loop.manifold = false;  // does not close: a chain through a non-manifold vertex
        break;
      }
      e = static_cast<std::size_t>(next);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

VertexRings face_side_neighbours(const Eigen::MatrixXi& F, Index vertex_count) {
  check_faces(F, vertex_count, "face_side_neighbours");
  const EdgeTopology topology = edge_topology(F, vertex_count);
  std::vector<int> degree(static_cast<std::size_t>(vertex_count), 0);
  for (Index e = 0; e < topology.n_edges(); ++e) {
    ++degree[static_cast<std::size_t>(topology.ends(e, 0))];
    ++degree[static_cast<std::size_t>(topology.ends(e, 1))];
  }
  VertexRings neighbours(static_cast<std::size_t>(vertex_count));
  for (std::size_t v = 0; v < neighbours.size(); ++v)
    neighbours[v].reserve(static_cast<std::size_t>(degree[v]));
  // Edges come ordered by (smaller, larger) vertex, so every list fills in ascending order:
  // first the smaller neighbours (edges where v is the larger end), then the larger ones.
  for (Index e = 0; e < topology.n_edges(); ++e) {
    const Index a = topology.ends(e, 0), b = topology.ends(e, 1);
    neighbours[static_cast<std::size_t>(a)].push_back(b);
    neighbours[static_cast<std::size_t>(b)].push_back(a);
  }
  return neighbours;
}

CompressedLists vertex_faces(const Eigen::MatrixXi& F, Index vertex_count) {
  check_faces(F, vertex_count, "vertex_faces");
  // Corner k of face f counts unless an earlier corner of f holds the same vertex.
  const auto first_at = [&](Index f, int k) {
    for (int j = 0; j < k; ++j)
      if (F(f, j) == F(f, k)) return false;
    return true;
  };
  CompressedLists faces;
  faces.start.assign(static_cast<std::size_t>(vertex_count) + 1, 0);
  for (Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k)
      if (first_at(f, k)) ++faces.start[static_cast<std::size_t>(F(f, k)) + 1];
  for (std::size_t v = 0; v + 1 < faces.start.size(); ++v) faces.start[v + 1] += faces.start[v];
  faces.items.resize(static_cast<std::size_t>(faces.start.back()));
  std::vector<int> next(faces.start.begin(), faces.start.end() - 1);
  for (Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k)
      if (first_at(f, k))
        faces.items[static_cast<std::size_t>(next[static_cast<std::size_t>(F(f, k))]++)] =
            static_cast<int>(f);
  return faces;
}

std::vector<Index> vertex_ring(const Eigen::MatrixXi& F, const CompressedLists& faces, Index v) {
  std::vector<Index> ring;
  for (const int f : faces[v]) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      if (F(f, k) != v) continue;
      for (const int u : {F(f, (k + 1) % n), F(f, (k + n - 1) % n)})
        if (u != v) ring.push_back(u);
    }
  }
  std::sort(ring.begin(), ring.end());
  ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  return ring;
}

std::vector<std::vector<Index>> grow_rings(const VertexRings& rings,
                                           const std::vector<Index>& seeds, int k,
                                           const Eigen::VectorXi& enterable) {
  const Index n = static_cast<Index>(rings.size());
  if (k < 0)
    throw InvalidInput("grow_rings: the number of rings must be >= 0, got " + std::to_string(k));
  if (enterable.size() != 0 && enterable.size() != n)
    throw InvalidInput("grow_rings: enterable has " + std::to_string(enterable.size()) +
                       " entries for " + std::to_string(n) + " vertices");
  std::vector<char> reached(static_cast<std::size_t>(n), 0);
  std::vector<std::vector<Index>> result(1);
  for (const Index v : seeds) {
    if (v < 0 || v >= n)
      throw InvalidInput("grow_rings: seed " + std::to_string(v) + " is outside 0.." +
                         std::to_string(n - 1));
    if (!reached[static_cast<std::size_t>(v)]) {
      reached[static_cast<std::size_t>(v)] = 1;
      result[0].push_back(v);
    }
  }
  std::sort(result[0].begin(), result[0].end());
  for (int r = 1; r <= k && !result.back().empty(); ++r) {
    std::vector<Index> next;
    for (const Index v : result.back())
      for (const Index u : rings[static_cast<std::size_t>(v)]) {
        if (reached[static_cast<std::size_t>(u)] || (enterable.size() != 0 && enterable(u) != 1))
          continue;
        reached[static_cast<std::size_t>(u)] = 1;
        next.push_back(u);
      }
    std::sort(next.begin(), next.end());
    result.push_back(std::move(next));
  }
  return result;
}

}  // namespace head_recon
