// OpenMesh default-constructs its Vec3d properties uninitialised when it adds a vertex
// (PropertyT::push_back); every position is assigned right after, but GCC's
// -Wmaybe-uninitialized reports the copy inside libstdc++, whose headers are first included
// through Eigen. The diagnostic state is positional, so it has to be set before any include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "head_recon/subdivision.h"

#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/CatmullClarkT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using LoopMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;

constexpr int kMaxLevels = 5;

std::string at_face(const std::string& what, Eigen::Index f) {
  return what + ": face " + std::to_string(f);
}

// Throws unless levels is in [0, kMaxLevels] and the mesh has faces.
void check_levels(const Mesh& mesh, const SubdivideOptions& options, const std::string& what) {
  validate_mesh(mesh, what);
  if (mesh.F.rows() == 0)
    throw InvalidInput(what + ": the mesh has no faces (a point cloud cannot be subdivided)");
  if (options.levels < 0 || options.levels > kMaxLevels) {
    throw InvalidInput(what + ": levels must be in [0, " + std::to_string(kMaxLevels) + "], got " +
                       std::to_string(options.levels) +
                       " (each level multiplies the face count by 4)");
  }
}

// Throws if `final_faces` faces of `corners` corners each, plus the input's vertices, would
// not be addressable by 32-bit indices (half-edges are the largest count).
void check_index_range(const Mesh& mesh, std::int64_t final_faces, int corners,
                       const SubdivideOptions& options, const std::string& what) {
  if (corners * final_faces + mesh.V.rows() > std::numeric_limits<int>::max()) {
    throw InvalidInput(what + ": " + std::to_string(options.levels) +
                       " levels would give more faces than 32-bit indices can address");
  }
}

// The input's triangles as #F by 3, rejecting quads and faces with a repeated vertex.
Eigen::MatrixXi triangle_faces(const Mesh& mesh) {
  const std::string what = "loop_subdivide";
  if (mesh.F.cols() == 4) {
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      if (face_size(mesh.F, f) == 4) {
        throw InvalidInput(at_face(what, f) +
                           " is a quad; Loop subdivision needs triangles (quad meshes take "
                           "Catmull-Clark subdivision)");
      }
    }
  }
  const Eigen::MatrixXi T = mesh.F.leftCols(3);
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    if (T(f, 0) == T(f, 1) || T(f, 1) == T(f, 2) || T(f, 2) == T(f, 0)) {
      throw InvalidInput(at_face(what, f) + " uses one vertex twice (degenerate triangle)");
    }
  }
  return T;
}

// Throws if a face of a triangle/quad matrix uses one vertex twice.
void check_distinct_corners(const Eigen::MatrixXi& F, const std::string& what) {
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        if (F(f, i) == F(f, j)) {
          throw InvalidInput(at_face(what, f) + " uses one vertex twice (degenerate face)");
        }
      }
    }
  }
}

// True if the mesh carries per-corner UVs; throws if UV/FUV are present but inconsistent.
bool check_uvs(const Mesh& mesh, const std::string& what) {
  if (mesh.UV.rows() == 0 && mesh.FUV.rows() == 0) return false;
  if (mesh.UV.rows() == 0 || mesh.FUV.rows() == 0) {
    throw InvalidInput(what + ": UV and FUV must be given together (or neither)");
  }
  if (mesh.UV.cols() != 2) throw InvalidInput(what + ": UV must be #T by 2");
  if (mesh.FUV.rows() != mesh.F.rows() || mesh.FUV.cols() != mesh.F.cols()) {
    throw InvalidInput(what + ": FUV must have the shape of F");
  }
  if (!mesh.UV.allFinite()) throw InvalidInput(what + ": UV holds NaN or Inf");
  for (Eigen::Index f = 0; f < mesh.FUV.rows(); ++f) {
    for (int k = 0; k < face_size(mesh.F, f); ++k) {
      if (mesh.FUV(f, k) < 0 || mesh.FUV(f, k) >= mesh.UV.rows()) {
        throw InvalidInput(at_face(what, f) + " has a UV index outside 0..#UV-1");
      }
    }
  }
  return true;
}

void check_per_vertex(const Eigen::MatrixXd& values, Eigen::Index vertices, const std::string& name,
                      const std::string& what) {
  if (values.size() == 0) return;
  if (values.rows() != vertices) {
    std::ostringstream msg;
    msg << what << ": " << name << " has " << values.rows() << " rows for " << vertices
        << " vertices";
    throw InvalidInput(msg.str());
  }
  if (!values.allFinite()) throw InvalidInput(what + ": " + name + " holds NaN or Inf");
}

// Checks everything carried to the new vertices; returns true if the mesh has UVs.
bool check_carried(const Mesh& mesh, const Eigen::MatrixXd& vertex_attributes,
                   const Eigen::VectorXi& labels, const std::string& what) {
  const bool has_uvs = check_uvs(mesh, what);
  if (mesh.has_colors() && mesh.C.cols() != 3) throw InvalidInput(what + ": C must be #V by 3");
  check_per_vertex(mesh.C, mesh.V.rows(), "C (vertex colours)", what);
  check_per_vertex(vertex_attributes, mesh.V.rows(), "vertex_attributes", what);
  if (labels.size() != 0 && labels.size() != mesh.V.rows()) {
    throw InvalidInput(what + ": labels has " + std::to_string(labels.size()) + " entries for " +
                       std::to_string(mesh.V.rows()) + " vertices");
  }
  return has_uvs;
}

// An OpenMesh mesh of V and the (triangle or padded quad) faces F; throws InvalidInput if the
// faces do not form an oriented manifold.
template <class OMesh>
OMesh build_om_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& what) {
  OMesh om;
  om.reserve(static_cast<size_t>(V.rows()), static_cast<size_t>(2 * F.rows() + V.rows()),
             static_cast<size_t>(F.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    om.add_vertex(typename OMesh::Point(V(v, 0), V(v, 1), V(v, 2)));
  std::vector<typename OMesh::VertexHandle> corners;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    corners.clear();
    for (int k = 0; k < face_size(F, f); ++k) corners.push_back(om.vertex_handle(F(f, k)));
    if (!om.add_face(corners).is_valid()) {
      throw InvalidInput(
          at_face(what, f) +
          " does not fit a manifold, consistently oriented mesh (an edge would "
          "have more than two faces, or neighbouring faces are oriented oppositely)");
    }
  }
  for (const auto vh : om.vertices()) {
    if (!om.is_manifold(vh)) {
      throw InvalidInput(what + ": vertex " + std::to_string(vh.idx()) +
                         " is non-manifold (its faces form more than one fan)");
    }
  }
  return om;
}

// One level of Loop subdivision in place. Returns the parents (#V' by 2) of the vertices,
// indices of the mesh before this level, found from the new connectivity.
Eigen::MatrixXi subdivide_once(LoopMesh& om) {
  const int old_vertices = static_cast<int>(om.n_vertices());
  const size_t old_faces = om.n_faces();
  std::vector<std::pair<int, int>> old_edges;
  old_edges.reserve(om.n_edges());
  for (const auto eh : om.edges()) {
    const int a = eh.v0().idx(), b = eh.v1().idx();
    old_edges.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(old_edges.begin(), old_edges.end());

  // LoopT leaves isolated vertices without a position and tabulates weights per valence.
  std::vector<std::pair<LoopMesh::VertexHandle, LoopMesh::Point>> isolated;
  size_t max_valence = 0;
  for (const auto vh : om.vertices()) {
    if (om.is_isolated(vh)) isolated.emplace_back(vh, om.point(vh));
    max_valence = std::max(max_valence, static_cast<size_t>(om.valence(vh)));
  }
  OpenMesh::Subdivider::Uniform::LoopT<LoopMesh> loop;
  loop.init_weights(max_valence + 1);
  if (!loop(om, 1)) throw SolverError("loop_subdivide: OpenMesh's Loop subdivider failed");
  for (const auto& [vh, point] : isolated) om.set_point(vh, point);

  if (om.n_vertices() != old_vertices + old_edges.size() || om.n_faces() != 4 * old_faces) {
    throw SolverError(
        "loop_subdivide: the subdivided mesh does not have V + E vertices and 4 F faces");
  }
  Eigen::MatrixXi parents(static_cast<Eigen::Index>(om.n_vertices()), 2);
  std::vector<char> claimed(old_edges.size(), 0);
  for (const auto vh : om.vertices()) {
    const int v = vh.idx();
    int found[2] = {-1, -1};
    int count = 0;
    for (const auto wh : om.vv_range(vh)) {
      if (wh.idx() >= old_vertices) continue;
      if (v < old_vertices) {
        throw SolverError("loop_subdivide: original vertices " + std::to_string(v) + " and " +
                          std::to_string(wh.idx()) +
                          " are adjacent after subdivision; vertex order was not preserved");
      }
      if (count < 2) found[count] = wh.idx();
      ++count;
    }
    if (v < old_vertices) {
      parents.row(v) << v, v;
      continue;
    }
    const std::pair<int, int> edge(std::min(found[0], found[1]), std::max(found[0], found[1]));
    const auto it = std::lower_bound(old_edges.begin(), old_edges.end(), edge);
    if (count != 2 || it == old_edges.end() || *it != edge || claimed[it - old_edges.begin()]) {
      throw SolverError("loop_subdivide: new vertex " + std::to_string(v) +
                        " has no unique parent edge (it touches " + std::to_string(count) +
                        " original vertices)");
    }
    claimed[it - old_edges.begin()] = 1;
    parents.row(v) << edge.first, edge.second;
  }
  return parents;
}

void read_loop_mesh(const LoopMesh& om, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  for (const auto vh : om.vertices()) {
    const auto& p = om.point(vh);
    V.row(vh.idx()) << p[0], p[1], p[2];
  }
  F.resize(static_cast<Eigen::Index>(om.n_faces()), 3);
  for (const auto fh : om.faces()) {
    int k = 0;
    for (const auto vh : om.fv_range(fh)) F(fh.idx(), k++) = vh.idx();
  }
}

// Per-corner UVs of the new faces. Each new face lies inside one parent face (found from a
// directed parent edge it follows); its corners take the parent corner's UV or the mean of
// the parent edge's two corner UVs in that face. Edge UVs are shared where the two faces of
// the edge use the same pair of UV indices, so seams stay sharp.
void carry_uvs(const Eigen::MatrixXi& old_F, const Eigen::MatrixXi& new_F,
               const Eigen::MatrixXi& parents, int old_vertices, Eigen::MatrixXd& UV,
               Eigen::MatrixXi& FUV) {
  const EdgeTopology topology = edge_topology(old_F, old_vertices);
  if (has_repeated_side(topology, old_F))
    throw SolverError("loop_subdivide: a directed edge belongs to two faces");
  const auto corner_of = [&old_F](int f, int v) {
    for (int k = 0; k < 3; ++k) {
      if (old_F(f, k) == v) return k;
    }
    throw SolverError("loop_subdivide: a new face is not inside the parent face found for it");
  };
  const auto other = [&parents](int m, int v) {
    return parents(m, 0) == v ? parents(m, 1) : parents(m, 0);
  };

  const Eigen::MatrixXd old_UV = UV;
  const Eigen::MatrixXi old_FUV = FUV;
  std::vector<Eigen::RowVector2d> added;
  std::unordered_map<std::int64_t, int> edge_uv;  // (smaller, larger) UV index -> new UV index
  const auto uv_key = [&old_UV](int a, int b) {
    return static_cast<std::int64_t>(std::min(a, b)) * old_UV.rows() + std::max(a, b);
  };
  FUV.resize(new_F.rows(), 3);
  for (Eigen::Index g = 0; g < new_F.rows(); ++g) {
    const int c[3] = {new_F(g, 0), new_F(g, 1), new_F(g, 2)};
    int from = -1, to = -1;  // a directed edge of the parent face
    for (int i = 0; i < 3 && from < 0; ++i) {
      if (c[i] < old_vertices) {  // corner face: c[i] -> midpoint of (c[i], next parent corner)
        from = c[i];
        to = other(c[(i + 1) % 3], from);
      }
    }
    if (from < 0) {  // centre face: midpoints of (a, b) then (b, c) give a -> b
      const int a0 = parents(c[0], 0), a1 = parents(c[0], 1);
      to = (a0 == parents(c[1], 0) || a0 == parents(c[1], 1)) ? a0 : a1;
      from = other(c[0], to);
    }
    const int side = find_side(topology, old_F, from, to);
    if (side < 0) {
      throw SolverError("loop_subdivide: new face " + std::to_string(g) + " has no parent face");
    }
    const int f = EdgeTopology::face_of_side(side);
    for (int i = 0; i < 3; ++i) {
      const int uv_a = old_FUV(f, corner_of(f, parents(c[i], 0)));
      const int uv_b = old_FUV(f, corner_of(f, parents(c[i], 1)));
      if (uv_a == uv_b) {
        FUV(g, i) = uv_a;
        continue;
      }
      const int next = static_cast<int>(old_UV.rows() + static_cast<Eigen::Index>(added.size()));
      const auto [slot, inserted] = edge_uv.emplace(uv_key(uv_a, uv_b), next);
      if (inserted) added.push_back(0.5 * (old_UV.row(uv_a) + old_UV.row(uv_b)));
      FUV(g, i) = slot->second;
    }
  }
  UV.resize(old_UV.rows() + static_cast<Eigen::Index>(added.size()), 2);
  UV.topRows(old_UV.rows()) = old_UV;
  for (size_t i = 0; i < added.size(); ++i)
    UV.row(old_UV.rows() + static_cast<Eigen::Index>(i)) = added[i];
}

// Row v of the result is the mean of rows parents(v, 0) and parents(v, 1) of values.
Eigen::MatrixXd mean_of_parents(const Eigen::MatrixXd& values, const Eigen::MatrixXi& parents) {
  Eigen::MatrixXd result(parents.rows(), values.cols());
  for (Eigen::Index v = 0; v < parents.rows(); ++v) {
    result.row(v) = 0.5 * (values.row(parents(v, 0)) + values.row(parents(v, 1)));
  }
  return result;
}

// Edges of one Catmull-Clark level's input, numbered in order of first appearance walking
// the faces in order and each face's corners in order (the order of the new edge
// vertices), and the first corner of each face, which is also its first child quad.
struct EdgeNumbering {
  EdgeTopology topology;
  std::vector<int> number;        // per topology edge: its number
  Eigen::MatrixXi ends;           // per number: the endpoints, smaller first
  std::vector<int> offset;        // #F + 1
  int edge(int f, int k) const {  // the number of side (f, k), or -1
    const int e = topology.side_edge(f, k);
    return e < 0 ? -1 : number[static_cast<size_t>(e)];
  }
  int find(int a, int b) const {  // the number of the edge between a and b, or -1
    const int e = find_edge(topology, a, b);
    return e < 0 ? -1 : number[static_cast<size_t>(e)];
  }
};

EdgeNumbering number_edges(const Eigen::MatrixXi& F, Eigen::Index vertices) {
  EdgeNumbering numbering;
  numbering.topology = edge_topology(F, vertices);
  const EdgeTopology& topology = numbering.topology;
  numbering.number.assign(static_cast<size_t>(topology.n_edges()), -1);
  numbering.ends.resize(topology.n_edges(), 2);
  numbering.offset.resize(static_cast<size_t>(F.rows()) + 1);
  numbering.offset[0] = 0;
  int next = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    numbering.offset[f + 1] = numbering.offset[f] + n;
    for (int k = 0; k < n; ++k) {
      const int e = topology.side_edge(f, k);
      if (e < 0) continue;  // none: check_distinct_corners rejects such faces first
      int& number = numbering.number[static_cast<size_t>(e)];
      if (number >= 0) continue;
      number = next++;
      numbering.ends.row(number) = topology.ends.row(e);
    }
  }
  return numbering;
}

struct CatmullClarkLevel {
  Eigen::MatrixXd V;            // #V' by 3
  Eigen::MatrixXi F;            // #F' by 4 quads
  Eigen::MatrixXi parents;      // #V' by 2
  Eigen::VectorXi parent_face;  // #V'
};

// One Catmull-Clark level of (V, F) by OpenMesh, returned in the documented order. The
// OpenMesh output is matched to that order through its connectivity: every new vertex
// adjacent to two original vertices is the vertex of the edge between them, every child
// quad holds exactly one original corner c followed by the vertex of an edge (c, d), whose
// directed edge c -> d names the parent face.
CatmullClarkLevel catmull_clark_once(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                     const EdgeNumbering& edges, const std::string& what) {
  const int old_vertices = static_cast<int>(V.rows());
  const int old_edges = static_cast<int>(edges.ends.rows());
  const int old_faces = static_cast<int>(F.rows());
  const int total = old_vertices + old_edges + old_faces;
  const int quads = edges.offset.back();

  PolyMesh om = build_om_mesh<PolyMesh>(V, F, what);
  // CatmullClarkT divides by the valence of an isolated vertex; keep those where they are.
  std::vector<std::pair<PolyMesh::VertexHandle, PolyMesh::Point>> isolated;
  for (const auto vh : om.vertices()) {
    if (om.is_isolated(vh)) isolated.emplace_back(vh, om.point(vh));
  }
  OpenMesh::Subdivider::Uniform::CatmullClarkT<PolyMesh> catmull_clark;
  if (!catmull_clark(om, 1))
    throw SolverError(what + ": OpenMesh's Catmull-Clark subdivider failed");
  for (const auto& [vh, point] : isolated) om.set_point(vh, point);
  if (om.n_vertices() != static_cast<size_t>(total) || om.n_faces() != static_cast<size_t>(quads)) {
    throw SolverError(what +
                      ": the subdivided mesh does not have V + E + F vertices and one quad per "
                      "corner");
  }

  if (has_repeated_side(edges.topology, F))
    throw SolverError(what + ": a directed edge belongs to two faces");

  // order[v]: the documented index of OpenMesh's vertex v.
  std::vector<int> order(static_cast<size_t>(total), -1);
  std::vector<char> edge_claimed(static_cast<size_t>(old_edges), 0);
  std::vector<char> is_face_vertex(static_cast<size_t>(total), 0);
  for (int v = 0; v < old_vertices; ++v) order[v] = v;
  for (int v = old_vertices; v < total; ++v) {
    int found[2] = {-1, -1};
    int count = 0;
    for (const auto wh : om.vv_range(om.vertex_handle(static_cast<unsigned>(v)))) {
      if (wh.idx() >= old_vertices) continue;
      if (count < 2) found[count] = wh.idx();
      ++count;
    }
    if (count == 0) {
      is_face_vertex[v] = 1;
      continue;
    }
    const int edge = count == 2 ? edges.find(found[0], found[1]) : -1;
    if (edge < 0 || edge_claimed[edge]) {
      throw SolverError(what + ": new vertex " + std::to_string(v) +
                        " is neither a face vertex nor the vertex of a unique edge (it touches " +
                        std::to_string(count) + " original vertices)");
    }
    edge_claimed[edge] = 1;
    order[v] = old_vertices + edge;
  }

  CatmullClarkLevel level;
  level.F.resize(quads, 4);
  std::vector<char> quad_claimed(static_cast<size_t>(quads), 0);
  std::vector<int> vertex_of_face(static_cast<size_t>(old_faces), -1);
  const auto broken = [&what](const PolyMesh::FaceHandle fh, const std::string& why) {
    return SolverError(what + ": subdivided face " + std::to_string(fh.idx()) + " " + why);
  };
  for (const auto fh : om.faces()) {
    int q[4] = {-1, -1, -1, -1};
    int n = 0, corner = -1, originals = 0;
    for (const auto vh : om.fv_range(fh)) {
      if (n < 4) q[n] = vh.idx();
      if (vh.idx() < old_vertices) {
        corner = n;
        ++originals;
      }
      ++n;
    }
    if (n != 4) throw broken(fh, "is not a quad");
    if (originals != 1) throw broken(fh, "does not hold exactly one original vertex");
    const int c = q[corner], x = q[(corner + 1) % 4], w = q[(corner + 2) % 4],
              y = q[(corner + 3) % 4];
    if (order[x] < old_vertices || order[y] < old_vertices || !is_face_vertex[w])
      throw broken(fh, "is not (corner, edge vertex, face vertex, edge vertex)");
    const int a = edges.ends(order[x] - old_vertices, 0),
              b = edges.ends(order[x] - old_vertices, 1);
    const int d = a == c ? b : (b == c ? a : -1);
    const int side = d < 0 ? -1 : find_side(edges.topology, F, c, d);
    if (side < 0) throw broken(fh, "lies in no parent face");
    const int f = EdgeTopology::face_of_side(side);
    const int size = face_size(F, f);
    int k = 0;
    while (k < size && F(f, k) != c) ++k;
    const int first = edges.offset[f];
    if (k == size || order[y] != old_vertices + edges.edge(f, (k + size - 1) % size))
      throw broken(fh, "does not follow its parent face's corners");
    if (vertex_of_face[f] < 0 && order[w] < 0) {
      vertex_of_face[f] = w;
      order[w] = old_vertices + old_edges + f;
    } else if (vertex_of_face[f] != w) {
      throw broken(fh, "does not share its parent face's vertex");
    }
    if (quad_claimed[first + k]) throw broken(fh, "repeats a child quad");
    quad_claimed[first + k] = 1;
    level.F.row(first + k) << c, order[x], order[w], order[y];
  }
  for (int v = 0; v < total; ++v) {
    if (order[v] < 0)
      throw SolverError(what + ": new vertex " + std::to_string(v) + " has no parent");
  }

  level.V.resize(total, 3);
  for (const auto vh : om.vertices()) {
    const auto& p = om.point(vh);
    level.V.row(order[vh.idx()]) << p[0], p[1], p[2];
  }
  level.parents.resize(total, 2);
  level.parent_face = Eigen::VectorXi::Constant(total, -1);
  for (int v = 0; v < old_vertices; ++v) level.parents.row(v) << v, v;
  for (int e = 0; e < old_edges; ++e)
    level.parents.row(old_vertices + e) << edges.ends(e, 0), edges.ends(e, 1);
  for (int f = 0; f < old_faces; ++f) {
    level.parents.row(old_vertices + old_edges + f) << -1, -1;
    level.parent_face[old_vertices + old_edges + f] = f;
  }
  return level;
}

// Per-corner UVs of the child quads of one Catmull-Clark level (in the documented face
// order): parent corner UV, mean of the edge's two corner UVs in the parent face (shared by
// UV index pair), mean of the parent face's corner UVs.
void carry_catmull_clark_uvs(const Eigen::MatrixXi& old_F, const EdgeNumbering& edges,
                             Eigen::MatrixXd& UV, Eigen::MatrixXi& FUV) {
  const Eigen::MatrixXd old_UV = UV;
  const Eigen::MatrixXi old_FUV = FUV;
  std::vector<Eigen::RowVector2d> added;
  const auto next_index = [&]() {
    return static_cast<int>(old_UV.rows() + static_cast<Eigen::Index>(added.size()));
  };
  std::unordered_map<std::int64_t, int> edge_uv;  // (smaller, larger) UV index -> new UV index
  const auto edge_index = [&](int uv_a, int uv_b) {
    if (uv_a == uv_b) return uv_a;
    const auto key =
        static_cast<std::int64_t>(std::min(uv_a, uv_b)) * old_UV.rows() + std::max(uv_a, uv_b);
    const auto [slot, inserted] = edge_uv.emplace(key, next_index());
    if (inserted) added.push_back(0.5 * (old_UV.row(uv_a) + old_UV.row(uv_b)));
    return slot->second;
  };
  FUV.resize(edges.offset.back(), 4);
  for (Eigen::Index f = 0; f < old_F.rows(); ++f) {
    const int n = face_size(old_F, f);
    int centre = -1;
    for (int k = 0; k < n; ++k) {
      const int uv = old_FUV(f, k), uv_next = old_FUV(f, (k + 1) % n),
                uv_prev = old_FUV(f, (k + n - 1) % n);
      const int row = edges.offset[f] + k;
      FUV(row, 0) = uv;
      FUV(row, 1) = edge_index(uv, uv_next);
      if (centre < 0) {
        bool shared = true;
        Eigen::RowVector2d mean = Eigen::RowVector2d::Zero();
        for (int i = 0; i < n; ++i) {
          shared = shared && old_FUV(f, i) == uv;
          mean += old_UV.row(old_FUV(f, i)) / double(n);
        }
        centre = shared ? uv : next_index();
        if (!shared) added.push_back(mean);
      }
      FUV(row, 2) = centre;
      FUV(row, 3) = edge_index(uv_prev, uv);
    }
  }
  UV.resize(old_UV.rows() + static_cast<Eigen::Index>(added.size()), 2);
  UV.topRows(old_UV.rows()) = old_UV;
  for (size_t i = 0; i < added.size(); ++i)
    UV.row(old_UV.rows() + static_cast<Eigen::Index>(i)) = added[i];
}

// Row v of the result: the mean of the parent edge's rows of values, or of the parent
// face's corners' rows for a face vertex.
Eigen::MatrixXd mean_of_catmull_clark_parents(const Eigen::MatrixXd& values,
                                              const CatmullClarkLevel& level,
                                              const Eigen::MatrixXi& old_F) {
  Eigen::MatrixXd result(level.parents.rows(), values.cols());
  for (Eigen::Index v = 0; v < level.parents.rows(); ++v) {
    const int f = level.parent_face[v];
    if (f < 0) {
      result.row(v) = 0.5 * (values.row(level.parents(v, 0)) + values.row(level.parents(v, 1)));
      continue;
    }
    const int n = face_size(old_F, f);
    result.row(v).setZero();
    for (int k = 0; k < n; ++k) result.row(v) += values.row(old_F(f, k));
    result.row(v) /= double(n);
  }
  return result;
}

Eigen::VectorXi min_of_catmull_clark_parents(const Eigen::VectorXi& labels,
                                             const CatmullClarkLevel& level,
                                             const Eigen::MatrixXi& old_F) {
  Eigen::VectorXi result(level.parents.rows());
  for (Eigen::Index v = 0; v < result.size(); ++v) {
    const int f = level.parent_face[v];
    if (f < 0) {
      result[v] = std::min(labels[level.parents(v, 0)], labels[level.parents(v, 1)]);
      continue;
    }
    result[v] = labels[old_F(f, 0)];
    for (int k = 1; k < face_size(old_F, f); ++k)
      result[v] = std::min(result[v], labels[old_F(f, k)]);
  }
  return result;
}

}  // namespace

SubdivisionResult loop_subdivide(const Mesh& mesh, const SubdivideOptions& options,
                                 const Eigen::MatrixXd& vertex_attributes,
                                 const Eigen::VectorXi& labels) {
  const std::string what = "loop_subdivide";
  check_levels(mesh, options, what);
  check_index_range(mesh, static_cast<std::int64_t>(mesh.F.rows()) << (2 * options.levels), 3,
                    options, what);
  const Eigen::MatrixXi T = triangle_faces(mesh);
  const bool has_uvs = check_carried(mesh, vertex_attributes, labels, what);

  LoopMesh om = build_om_mesh<LoopMesh>(mesh.V, T, what);
  SubdivisionResult result;
  result.mesh.V = mesh.V;
  result.mesh.F = T;
  result.mesh.C = mesh.C;
  if (has_uvs) {
    result.mesh.UV = mesh.UV;
    result.mesh.FUV = mesh.FUV.leftCols(3);
  }
  result.vertex_attributes = vertex_attributes;
  result.labels = labels;
  result.parents.resize(mesh.V.rows(), 2);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) result.parents.row(v) << int(v), int(v);

  for (int level = 0; level < options.levels; ++level) {
    const int old_vertices = static_cast<int>(om.n_vertices());
    const Eigen::MatrixXi old_F = result.mesh.F;
    result.parents = subdivide_once(om);
    read_loop_mesh(om, result.mesh.V, result.mesh.F);
    if (has_uvs)
      carry_uvs(old_F, result.mesh.F, result.parents, old_vertices, result.mesh.UV,
                result.mesh.FUV);
    if (result.mesh.has_colors()) result.mesh.C = mean_of_parents(result.mesh.C, result.parents);
    if (result.vertex_attributes.size() != 0) {
      result.vertex_attributes = mean_of_parents(result.vertex_attributes, result.parents);
    }
    if (result.labels.size() != 0) {
      Eigen::VectorXi next(result.parents.rows());
      for (Eigen::Index v = 0; v < next.size(); ++v) {
        next[v] =
            std::min(result.labels[result.parents(v, 0)], result.labels[result.parents(v, 1)]);
      }
      result.labels = std::move(next);
    }
  }
  result.parent_face = Eigen::VectorXi::Constant(result.mesh.V.rows(), -1);
  if (mesh.has_normals()) result.mesh.N = vertex_normals(result.mesh.V, result.mesh.F);
  return result;
}

SubdivisionResult catmull_clark_subdivide(const Mesh& mesh, const SubdivideOptions& options,
                                          const Eigen::MatrixXd& vertex_attributes,
                                          const Eigen::VectorXi& labels) {
  const std::string what = "catmull_clark_subdivide";
  check_levels(mesh, options, what);
  if (options.levels > 0) {
    std::int64_t corners = 0;
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) corners += face_size(mesh.F, f);
    check_index_range(mesh, corners << (2 * (options.levels - 1)), 4, options, what);
  }
  check_distinct_corners(mesh.F, what);
  const bool has_uvs = check_carried(mesh, vertex_attributes, labels, what);
  // Each level builds its own OpenMesh mesh, which rejects non-manifold input; without
  // levels the input is checked the same way.
  if (options.levels == 0) build_om_mesh<PolyMesh>(mesh.V, mesh.F, what);

  SubdivisionResult result;
  result.mesh.V = mesh.V;
  result.mesh.F = mesh.F;
  result.mesh.C = mesh.C;
  if (has_uvs) {
    result.mesh.UV = mesh.UV;
    result.mesh.FUV = mesh.FUV;
  }
  result.vertex_attributes = vertex_attributes;
  result.labels = labels;
  result.parents.resize(mesh.V.rows(), 2);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) result.parents.row(v) << int(v), int(v);
  result.parent_face = Eigen::VectorXi::Constant(mesh.V.rows(), -1);

  for (int step = 0; step < options.levels; ++step) {
    const EdgeNumbering edges = number_edges(result.mesh.F, result.mesh.V.rows());
    CatmullClarkLevel level = catmull_clark_once(result.mesh.V, result.mesh.F, edges, what);
    if (has_uvs) carry_catmull_clark_uvs(result.mesh.F, edges, result.mesh.UV, result.mesh.FUV);
    if (result.mesh.has_colors())
      result.mesh.C = mean_of_catmull_clark_parents(result.mesh.C, level, result.mesh.F);
    if (result.vertex_attributes.size() != 0) {
      result.vertex_attributes =
          mean_of_catmull_clark_parents(result.vertex_attributes, level, result.mesh.F);
    }
    if (result.labels.size() != 0)
      result.labels = min_of_catmull_clark_parents(result.labels, level, result.mesh.F);
    result.mesh.V = std::move(level.V);
    result.mesh.F = std::move(level.F);
    result.parents = std::move(level.parents);
    result.parent_face = std::move(level.parent_face);
  }
  if (mesh.has_normals()) result.mesh.N = vertex_normals(result.mesh.V, result.mesh.F);
  return result;
}

SubdivisionResult subdivide(const Mesh& mesh, const SubdivideOptions& options,
                            const Eigen::MatrixXd& vertex_attributes,
                            const Eigen::VectorXi& labels) {
  SubdivisionScheme scheme = options.scheme;
  if (scheme == SubdivisionScheme::automatic) {
    bool has_quad = false;
    for (Eigen::Index f = 0; f < mesh.F.rows() && !has_quad; ++f)
      has_quad = mesh.F.cols() == 4 && face_size(mesh.F, f) == 4;
    scheme = has_quad ? SubdivisionScheme::catmull_clark : SubdivisionScheme::loop;
  }
  if (scheme == SubdivisionScheme::catmull_clark)
    return catmull_clark_subdivide(mesh, options, vertex_attributes, labels);
  if (scheme == SubdivisionScheme::loop)
    return loop_subdivide(mesh, options, vertex_attributes, labels);
  throw InvalidInput("subdivide: unknown subdivision scheme");
}

}  // namespace head_recon
