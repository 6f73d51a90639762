// OpenMesh default-constructs its Vec3d properties uninitialised when it adds a vertex
// (PropertyT::push_back); every position is assigned right after, but GCC's
// -Wmaybe-uninitialized reports the copy inside libstdc++, whose headers are first included
// through Eigen. The diagnostic state is positional, so it has to be set before any include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "head_recon/subdivision.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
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

namespace head_recon {

namespace {

struct LoopTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using LoopMesh = OpenMesh::TriMesh_ArrayKernelT<LoopTraits>;

constexpr int kMaxLevels = 5;

std::string at_face(Eigen::Index f) { return "loop_subdivide: face " + std::to_string(f); }

// The input's triangles as #F by 3, rejecting quads and faces with a repeated vertex.
Eigen::MatrixXi triangle_faces(const Mesh& mesh) {
  if (mesh.F.cols() == 4) {
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      if (face_size(mesh.F, f) == 4) {
        throw InvalidInput(at_face(f) +
                           " is a quad; Loop subdivision needs triangles (quad meshes take "
                           "Catmull-Clark subdivision)");
      }
    }
  }
  const Eigen::MatrixXi T = mesh.F.leftCols(3);
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    if (T(f, 0) == T(f, 1) || T(f, 1) == T(f, 2) || T(f, 2) == T(f, 0)) {
      throw InvalidInput(at_face(f) + " uses one vertex twice (degenerate triangle)");
    }
  }
  return T;
}

// True if the mesh carries per-corner UVs; throws if UV/FUV are present but inconsistent.
bool check_uvs(const Mesh& mesh) {
  if (mesh.UV.rows() == 0 && mesh.FUV.rows() == 0) return false;
  if (mesh.UV.rows() == 0 || mesh.FUV.rows() == 0) {
    throw InvalidInput("loop_subdivide: UV and FUV must be given together (or neither)");
  }
  if (mesh.UV.cols() != 2) throw InvalidInput("loop_subdivide: UV must be #T by 2");
  if (mesh.FUV.rows() != mesh.F.rows() || mesh.FUV.cols() != mesh.F.cols()) {
    throw InvalidInput("loop_subdivide: FUV must have the shape of F");
  }
  if (!mesh.UV.allFinite()) throw InvalidInput("loop_subdivide: UV holds NaN or Inf");
  for (Eigen::Index f = 0; f < mesh.FUV.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.FUV(f, k) < 0 || mesh.FUV(f, k) >= mesh.UV.rows()) {
        throw InvalidInput(at_face(f) + " has a UV index outside 0..#UV-1");
      }
    }
  }
  return true;
}

void check_per_vertex(const Eigen::MatrixXd& values, Eigen::Index vertices,
                      const std::string& what) {
  if (values.size() == 0) return;
  if (values.rows() != vertices) {
    std::ostringstream msg;
    msg << "loop_subdivide: " << what << " has " << values.rows() << " rows for " << vertices
        << " vertices";
    throw InvalidInput(msg.str());
  }
  if (!values.allFinite()) throw InvalidInput("loop_subdivide: " + what + " holds NaN or Inf");
}

LoopMesh build_loop_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  LoopMesh om;
  om.reserve(static_cast<size_t>(V.rows()), static_cast<size_t>(3 * T.rows()),
             static_cast<size_t>(T.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    om.add_vertex(LoopMesh::Point(V(v, 0), V(v, 1), V(v, 2)));
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    const auto fh = om.add_face(om.vertex_handle(T(f, 0)), om.vertex_handle(T(f, 1)),
                                om.vertex_handle(T(f, 2)));
    if (!fh.is_valid()) {
      throw InvalidInput(
          at_face(f) +
          " does not fit a manifold, consistently oriented mesh (an edge would "
          "have more than two faces, or neighbouring faces are oriented oppositely)");
    }
  }
  for (const auto vh : om.vertices()) {
    if (!om.is_manifold(vh)) {
      throw InvalidInput("loop_subdivide: vertex " + std::to_string(vh.idx()) +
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
  const auto key = [old_vertices](int a, int b) {
    return static_cast<std::int64_t>(a) * old_vertices + b;
  };
  std::unordered_map<std::int64_t, int> face_of_directed_edge;
  face_of_directed_edge.reserve(static_cast<size_t>(3 * old_F.rows()));
  for (Eigen::Index f = 0; f < old_F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (!face_of_directed_edge.emplace(key(old_F(f, k), old_F(f, (k + 1) % 3)), int(f)).second) {
        throw SolverError("loop_subdivide: a directed edge belongs to two faces");
      }
    }
  }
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
    const auto it = face_of_directed_edge.find(key(from, to));
    if (it == face_of_directed_edge.end()) {
      throw SolverError("loop_subdivide: new face " + std::to_string(g) + " has no parent face");
    }
    const int f = it->second;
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

}  // namespace

SubdivisionResult loop_subdivide(const Mesh& mesh, const SubdivideOptions& options,
                                 const Eigen::MatrixXd& vertex_attributes,
                                 const Eigen::VectorXi& labels) {
  validate_mesh(mesh, "loop_subdivide");
  if (mesh.F.rows() == 0)
    throw InvalidInput(
        "loop_subdivide: the mesh has no faces (a point cloud cannot be subdivided)");
  if (options.levels < 0 || options.levels > kMaxLevels) {
    throw InvalidInput("loop_subdivide: levels must be in [0, " + std::to_string(kMaxLevels) +
                       "], got " + std::to_string(options.levels) +
                       " (each level multiplies the face count by 4)");
  }
  const std::int64_t final_faces = static_cast<std::int64_t>(mesh.F.rows()) << (2 * options.levels);
  if (3 * final_faces + mesh.V.rows() > std::numeric_limits<int>::max()) {
    throw InvalidInput("loop_subdivide: " + std::to_string(options.levels) +
                       " levels would give more faces than 32-bit indices can address");
  }
  const Eigen::MatrixXi T = triangle_faces(mesh);
  const bool has_uvs = check_uvs(mesh);
  if (mesh.has_colors() && mesh.C.cols() != 3)
    throw InvalidInput("loop_subdivide: C must be #V by 3");
  check_per_vertex(mesh.C, mesh.V.rows(), "C (vertex colours)");
  check_per_vertex(vertex_attributes, mesh.V.rows(), "vertex_attributes");
  if (labels.size() != 0 && labels.size() != mesh.V.rows()) {
    throw InvalidInput("loop_subdivide: labels has " + std::to_string(labels.size()) +
                       " entries for " + std::to_string(mesh.V.rows()) + " vertices");
  }

  LoopMesh om = build_loop_mesh(mesh.V, T);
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
  if (mesh.has_normals()) result.mesh.N = vertex_normals(result.mesh.V, result.mesh.F);
  return result;
}

}  // namespace head_recon
