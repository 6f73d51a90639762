// OpenMesh default-constructs a new vertex's Vec3d position uninitialised
// (PropertyT::push_back) before assigning it; GCC's -Wmaybe-uninitialized reports the copy
// inside libstdc++, first included through Eigen, so the diagnostic is set before any include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "head_recon/fill_holes.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <unordered_map>
#include <utility>

#include "head_recon/exceptions.h"
#include "head_recon/laplacian.h"
#include "head_recon/parallel.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

struct PatchTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using PatchMesh = OpenMesh::TriMesh_ArrayKernelT<PatchTraits>;

OpenMesh::Vec3d to_om(const Eigen::Vector3d& p) { return OpenMesh::Vec3d(p.x(), p.y(), p.z()); }
Eigen::Vector3d to_eigen(const OpenMesh::Vec3d& p) { return Eigen::Vector3d(p[0], p[1], p[2]); }

// Connectivity of the input triangles around the holes: their edges, the triangles at
// every vertex and the boundary loops with their lengths.
struct Boundary {
  struct Loop : BoundaryLoop {
    double length = 0.0;
  };
  EdgeTopology edges;
  CompressedLists triangles_at;
  std::vector<Loop> loops;

  // The input has an edge between a and b.
  bool has_edge(int a, int b) const { return find_edge(edges, a, b) >= 0; }
};

Boundary find_boundary(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  Boundary boundary;
  boundary.edges = edge_topology(T, V.rows());
  boundary.triangles_at = vertex_faces(T, V.rows());
  for (BoundaryLoop& walked : boundary_loops(T, boundary.edges)) {
    Boundary::Loop loop{std::move(walked)};
    const std::size_t n = loop.vertices.size();
    for (std::size_t k = 0; k < n; ++k) {
      const int to = k + 1 < n ? loop.vertices[k + 1] : loop.end;
      loop.length += (V.row(to) - V.row(loop.vertices[k])).norm();
    }
    boundary.loops.push_back(std::move(loop));
  }
  return boundary;
}

// Minimum-weight triangulation of a boundary loop (Liepa 2003): weights compare the largest
// dihedral angle first, then the area. Returns triangles as loop positions, oriented
// against the loop (so they match the faces around it); empty if every triangulation
// would duplicate an existing edge. Angles are compared by their cosines (the largest
// angle has the smallest cosine), so no arc cosine is taken.
struct Weight {
  double cosine = -std::numeric_limits<double>::infinity();  // of the largest angle
  double area = std::numeric_limits<double>::infinity();
  bool operator<(const Weight& o) const {
    return cosine != o.cosine ? cosine > o.cosine : area < o.area;
  }
  bool finite() const { return std::isfinite(cosine); }
};

// Cosine of the angle between normals a and b of lengths la and lb; -1 (the largest angle)
// if either is zero.
double dihedral_cosine(const Eigen::Vector3d& a, double la, const Eigen::Vector3d& b, double lb) {
  if (la <= 0.0 || lb <= 0.0) return -1.0;
  return std::clamp(a.dot(b) / (la * lb), -1.0, 1.0);
}

std::vector<Eigen::Vector3i> triangulate_loop(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                              const Boundary& boundary,
                                              const Boundary::Loop& loop) {
  const int n = static_cast<int>(loop.vertices.size());
  std::vector<Eigen::Vector3d> p(n);
  for (int k = 0; k < n; ++k) p[k] = V.row(loop.vertices[k]).transpose();
  auto at = [n](int i, int j) { return static_cast<size_t>(i) * n + j; };
  std::vector<Weight> W(static_cast<size_t>(n) * n);
  std::vector<int> split(static_cast<size_t>(n) * n, -1);
  // Normal (and its length) of the face on the other side of chord (i, j), i < j: the
  // mesh triangle for a loop edge, else the best triangle over the chord once known.
  std::vector<Eigen::Vector3d> across(static_cast<size_t>(n) * n);
  std::vector<double> across_length(static_cast<size_t>(n) * n, 0.0);
  // Normal of the mesh triangle on the other side of loop edge k (from k to k + 1).
  auto outside_normal = [&](int k) -> Eigen::Vector3d {
    const Eigen::Vector3d a = V.row(T(loop.faces[k], 0)), b = V.row(T(loop.faces[k], 1)),
                          c = V.row(T(loop.faces[k], 2));
    return (b - a).cross(c - a);
  };
  for (int k = 0; k + 1 < n; ++k) {
    across[at(k, k + 1)] = outside_normal(k);
    across_length[at(k, k + 1)] = across[at(k, k + 1)].norm();
    W[at(k, k + 1)] = Weight{1.0, 0.0};
  }
  const Eigen::Vector3d closing_outside = outside_normal(n - 1);
  const double closing_length = closing_outside.norm();
  for (int span = 2; span < n; ++span) {
    for (int i = 0; i + span < n; ++i) {
      const int j = i + span;
      const bool closing = (i == 0 && j == n - 1);
      if (!closing && boundary.has_edge(loop.vertices[i], loop.vertices[j])) continue;
      Weight best;
      for (int m = i + 1; m < j; ++m) {
        const Weight& left = W[at(i, m)];
        const Weight& right = W[at(m, j)];
        if (!left.finite() || !right.finite()) continue;
        const Eigen::Vector3d nt = (p[j] - p[i]).cross(p[m] - p[i]);
        const double length = nt.norm();
        double cosine = std::min(
            {left.cosine, right.cosine,
             dihedral_cosine(nt, length, across[at(i, m)], across_length[at(i, m)]),
             dihedral_cosine(nt, length, across[at(m, j)], across_length[at(m, j)])});
        if (closing)
          cosine = std::min(cosine, dihedral_cosine(nt, length, closing_outside, closing_length));
        const Weight w{cosine, left.area + right.area + 0.5 * length};
        if (w < best) {
          best = w;
          split[at(i, j)] = m;
        }
      }
      W[at(i, j)] = best;
      if (best.finite()) {
        const int m = split[at(i, j)];
        across[at(i, j)] = (p[j] - p[i]).cross(p[m] - p[i]);
        across_length[at(i, j)] = across[at(i, j)].norm();
      }
    }
  }
  std::vector<Eigen::Vector3i> triangles;
  if (!W[at(0, n - 1)].finite()) return triangles;
  std::vector<std::pair<int, int>> stack{{0, n - 1}};
  while (!stack.empty()) {
    const auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const int m = split[at(i, j)];
    triangles.emplace_back(i, j, m);
    stack.emplace_back(i, m);
    stack.emplace_back(m, j);
  }
  return triangles;
}

double corner_angle(const OpenMesh::Vec3d& at, const OpenMesh::Vec3d& a, const OpenMesh::Vec3d& b) {
  const Eigen::Vector3d u = to_eigen(a - at), v = to_eigen(b - at);
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

// Liepa's refinement: split triangles whose centroid is farther (times sqrt 2) from each
// corner than the local edge-length scale sigma, then flip edges to Delaunay, until no
// triangle is split. The first `fixed` vertices are the loop (sigma from the mesh around).
void refine_patch(PatchMesh& patch, std::vector<double>& sigma, int fixed, const Boundary& boundary,
                  const std::vector<int>& loop_vertices) {
  const double alpha = std::sqrt(2.0);
  auto relax = [&]() {
    for (int pass = 0; pass < 50; ++pass) {
      bool flipped = false;
      for (auto e : patch.edges()) {
        if (patch.is_boundary(e)) continue;
        const auto h0 = patch.halfedge_handle(e, 0), h1 = patch.halfedge_handle(e, 1);
        const auto a = patch.from_vertex_handle(h0), b = patch.to_vertex_handle(h0);
        const auto c = patch.to_vertex_handle(patch.next_halfedge_handle(h0));
        const auto d = patch.to_vertex_handle(patch.next_halfedge_handle(h1));
        const double opposite = corner_angle(patch.point(c), patch.point(a), patch.point(b)) +
                                corner_angle(patch.point(d), patch.point(a), patch.point(b));
        if (opposite <= M_PI + 1e-9 || !patch.is_flip_ok(e)) continue;
        if (c.idx() < fixed && d.idx() < fixed &&
            boundary.has_edge(loop_vertices[c.idx()], loop_vertices[d.idx()])) {
          continue;
        }
        patch.flip(e);
        flipped = true;
      }
      if (!flipped) return;
    }
  };
  relax();
  const size_t max_vertices = 200000;
  for (int round = 0; round < 100 && patch.n_vertices() < max_vertices; ++round) {
    std::vector<std::pair<PatchMesh::FaceHandle, OpenMesh::Vec3d>> splits;
    for (auto f : patch.faces()) {
      OpenMesh::Vec3d centroid(0, 0, 0);
      double scale = 0.0;
      for (auto v : patch.fv_range(f)) {
        centroid += patch.point(v);
        scale += sigma[v.idx()];
      }
      centroid /= 3.0;
      scale /= 3.0;
      bool split = true;
      for (auto v : patch.fv_range(f)) {
        const double reach = alpha * (centroid - patch.point(v)).norm();
        if (reach <= scale || reach <= sigma[v.idx()]) split = false;
      }
      if (split) splits.emplace_back(f, centroid);
    }
    if (splits.empty()) return;
    for (const auto& [f, centroid] : splits) {
      double scale = 0.0;
      for (auto v : patch.fv_range(f)) scale += sigma[v.idx()];
      patch.split(f, centroid);
      sigma.push_back(scale / 3.0);
    }
    relax();
  }
}

// One hole's patch in the loop's own numbering: the loop's vertices 0..n-1 in loop order,
// the new (interior) vertices after them.
struct Patch {
  FilledHole filled;
  std::vector<Eigen::Vector3i> triangles;
  Eigen::MatrixXd X;                           // interior positions, #interior by 3
  Eigen::MatrixXd colors;                      // interior colours, when the mesh has them
  std::vector<Eigen::RowVector2d> corner_uvs;  // one per triangle corner, when it has UVs
};

// Edge-length scale of vertex v: the mean length of the edges around it.
double edge_scale(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Boundary& boundary,
                  int v) {
  const std::vector<Eigen::Index> around = vertex_ring(T, boundary.triangles_at, v);
  double sum = 0.0;
  for (const Eigen::Index u : around) sum += (V.row(u) - V.row(v)).norm();
  return around.empty() ? 0.0 : sum / double(around.size());
}

// The loop's triangles as an OpenMesh patch (loop vertex k is patch vertex k), refined
// towards 1/refine of the surrounding edge length when refine > 0. False if OpenMesh
// rejects a triangle.
bool build_patch(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Boundary& boundary,
                 const Boundary::Loop& loop, const std::vector<Eigen::Vector3i>& triangles,
                 int refine, PatchMesh& patch) {
  const int n = static_cast<int>(loop.vertices.size());
  std::vector<PatchMesh::VertexHandle> handles;
  std::vector<double> sigma;
  for (int k = 0; k < n; ++k) {
    handles.push_back(patch.add_vertex(to_om(V.row(loop.vertices[k]).transpose())));
    sigma.push_back(edge_scale(V, T, boundary, loop.vertices[k]) / std::max(refine, 1));
  }
  bool added = true;
  for (const auto& t : triangles) {
    added = added && patch.add_face(handles[t(0)], handles[t(1)], handles[t(2)]).is_valid();
  }
  if (!added) return false;
  if (refine > 0) refine_patch(patch, sigma, n, boundary, loop.vertices);
  return true;
}

// Positions of the patch's vertices after the first n (the new ones), #interior by 3.
Eigen::MatrixXd interior_positions(const PatchMesh& patch, int n) {
  const int count = static_cast<int>(patch.n_vertices());
  Eigen::MatrixXd X(count - n, 3);
  for (int k = n; k < count; ++k)
    X.row(k - n) = to_eigen(patch.point(patch.vertex_handle(k))).transpose();
  return X;
}

// The triangles the fairing energy sums over, by column: the patch's own (column = patch
// vertex) and the mesh triangles at the loop, whose corners off the loop get the columns
// from #patch vertices on, in the order `outer` lists their mesh vertices.
std::vector<Eigen::Vector3i> fairing_triangles(const PatchMesh& patch, const Eigen::MatrixXi& T,
                                               const Boundary& boundary,
                                               const Boundary::Loop& loop,
                                               std::vector<int>& outer) {
  const int n = static_cast<int>(loop.vertices.size());
  const int count = static_cast<int>(patch.n_vertices());
  std::unordered_map<int, int> column_of;  // global vertex outside the patch -> column
  for (int k = 0; k < n; ++k) column_of.emplace(loop.vertices[k], k);
  auto column = [&](int g) {
    auto [it, inserted] = column_of.emplace(g, count + int(outer.size()));
    if (inserted) outer.push_back(g);
    return it->second;
  };
  std::vector<Eigen::Vector3i> local;
  for (auto f : patch.faces()) {
    Eigen::Vector3i t;
    int c = 0;
    for (auto v : patch.fv_range(f)) t(c++) = v.idx();
    local.push_back(t);
  }
  std::vector<int> around;
  for (int k = 0; k < n; ++k) {
    const CompressedLists::Range incident = boundary.triangles_at[loop.vertices[k]];
    around.insert(around.end(), incident.begin(), incident.end());
  }
  std::sort(around.begin(), around.end());
  around.erase(std::unique(around.begin(), around.end()), around.end());
  for (int t : around) local.emplace_back(column(T(t, 0)), column(T(t, 1)), column(T(t, 2)));
  return local;
}

// One fairing solve: the interior positions minimising sum_r |(C x)_r|^2 / A_r over the
// patch's `count` vertices r, C the cotangent matrix and A_r the barycentric area, both
// measured with the interior at X; the loop and the `outer` ring stay where V has them.
Eigen::MatrixXd fairing_solve(const Eigen::MatrixXd& V, const Boundary::Loop& loop,
                              const std::vector<int>& outer,
                              const std::vector<Eigen::Vector3i>& local, int count,
                              const Eigen::MatrixXd& X) {
  const int n = static_cast<int>(loop.vertices.size());
  const int interior = count - n;
  const int columns = count + int(outer.size());
  Eigen::MatrixXd P(columns, 3);
  for (int k = 0; k < n; ++k) P.row(k) = V.row(loop.vertices[k]);
  P.middleRows(n, interior) = X;
  for (size_t o = 0; o < outer.size(); ++o) P.row(count + int(o)) = V.row(outer[o]);
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd area = Eigen::VectorXd::Zero(count);
  for (const auto& t : local) {
    for (int c = 0; c < 3; ++c) {
      const int i = t(c), j = t((c + 1) % 3), o = t((c + 2) % 3);
      const Eigen::Vector3d u = (P.row(i) - P.row(o)).transpose(),
                            w = (P.row(j) - P.row(o)).transpose();
      const double sine = u.cross(w).norm();
      if (sine <= 0.0) continue;
      const double weight = 0.5 * u.dot(w) / sine;  // half the cotangent at o
      if (i < count) entries.insert(entries.end(), {{i, j, weight}, {i, i, -weight}});
      if (j < count) entries.insert(entries.end(), {{j, i, weight}, {j, j, -weight}});
      if (t(c) < count) {
        const Eigen::Vector3d e1 = (P.row(t(1)) - P.row(t(0))).transpose();
        const Eigen::Vector3d e2 = (P.row(t(2)) - P.row(t(0))).transpose();
        const double triangle = 0.5 * e1.cross(e2).norm();
        area(t(c)) += triangle / 3.0;
      }
    }
  }
  Eigen::SparseMatrix<double> C(count, columns);
  C.setFromTriplets(entries.begin(), entries.end());
  Eigen::VectorXd inverse_area(count);
  for (int r = 0; r < count; ++r) inverse_area(r) = area(r) > 0.0 ? 1.0 / area(r) : 0.0;
  Eigen::VectorXi fixed = Eigen::VectorXi::Ones(columns);  // the loop and the outer ring
  fixed.segment(n, interior).setZero();
  return FixedSolve::least_squares(C, inverse_area, fixed, 0.0, "fill_holes: fairing").solve(P);
}

// Bi-Laplacian fairing of the patch's interior X: the loop and the ring of mesh vertices
// around it stay fixed, so the patch meets the surface tangentially. The weights are
// measured on the unfaired patch first, then once more on the faired one.
Eigen::MatrixXd fair_patch(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                           const Boundary& boundary, const Boundary::Loop& loop,
                           const PatchMesh& patch, Eigen::MatrixXd X) {
  std::vector<int> outer;
  const std::vector<Eigen::Vector3i> local = fairing_triangles(patch, T, boundary, loop, outer);
  const int count = static_cast<int>(patch.n_vertices());
  for (int pass = 0; pass < 2; ++pass) X = fairing_solve(V, loop, outer, local, count, X);
  return X;
}

// The patch's triangles as a face matrix (#faces by 3, patch vertex ids).
Eigen::MatrixXi patch_faces(const PatchMesh& patch) {
  Eigen::MatrixXi F(static_cast<Eigen::Index>(patch.n_faces()), 3);
  Eigen::Index row = 0;
  for (auto f : patch.faces()) {
    int c = 0;
    for (auto v : patch.fv_range(f)) F(row, c++) = v.idx();
    ++row;
  }
  return F;
}

// Holds the patch's first n vertices (the loop).
Eigen::VectorXi loop_fixed(int count, int n) {
  Eigen::VectorXi fixed = Eigen::VectorXi::Zero(count);
  fixed.head(n).setOnes();
  return fixed;
}

// Harmonic interpolation (uniform weights) over the patch of values given at its first n
// vertices (the loop): the values of the new vertices. Factorised once for several values.
class HarmonicFill {
 public:
  HarmonicFill(const PatchMesh& patch, int n)
      : n_(n),
        count_(static_cast<int>(patch.n_vertices())),
        solve_(FixedSolve::quadratic(
            uniform_laplacian(face_side_neighbours(patch_faces(patch), count_)),
            loop_fixed(count_, n), "fill_holes: interpolation")) {}

  // Values of the new vertices (#interior rows) from the loop's (n rows).
  Eigen::MatrixXd operator()(const Eigen::MatrixXd& loop_values) const {
    Eigen::MatrixXd values = Eigen::MatrixXd::Zero(count_, loop_values.cols());
    values.topRows(n_) = loop_values;
    return solve_.solve(values);
  }

 private:
  int n_, count_;
  FixedSolve solve_;
};

// Colours of the loop's vertices, one row each.
Eigen::MatrixXd loop_colors(const Mesh& mesh, const Boundary::Loop& loop) {
  const int n = static_cast<int>(loop.vertices.size());
  Eigen::MatrixXd colors(n, mesh.C.cols());
  for (int k = 0; k < n; ++k) colors.row(k) = mesh.C.row(loop.vertices[k]);
  return colors;
}

// UVs of the loop's vertices, one row each: the corner's UV in the face of the loop edge
// that starts at it.
Eigen::MatrixXd loop_uvs(const Mesh& mesh, const Eigen::VectorXi& face_of_triangle,
                         const Boundary::Loop& loop) {
  const int n = static_cast<int>(loop.vertices.size());
  Eigen::MatrixXd uvs(n, 2);
  for (int k = 0; k < n; ++k) {
    const int f = face_of_triangle[loop.faces[k]];
    for (int c = 0; c < face_size(mesh.F, f); ++c) {
      if (mesh.F(f, c) == loop.vertices[k]) uvs.row(k) = mesh.UV.row(mesh.FUV(f, c));
    }
  }
  return uvs;
}

// The patch's triangles in loop numbering into out.triangles, their area into
// out.filled.area and, when uvs_at_loop is not empty, one UV per corner into out.corner_uvs
// (the loop's for loop vertices, uvs_inside's for new ones).
void add_triangles(const Eigen::MatrixXd& V, const Boundary::Loop& loop, const PatchMesh& patch,
                   const Eigen::MatrixXd& X, const Eigen::MatrixXd& uvs_at_loop,
                   const Eigen::MatrixXd& uvs_inside, Patch& out) {
  const int n = static_cast<int>(loop.vertices.size());
  auto position = [&](int k) -> Eigen::Vector3d {
    return k < n ? Eigen::Vector3d(V.row(loop.vertices[k]).transpose())
                 : Eigen::Vector3d(X.row(k - n).transpose());
  };
  for (auto f : patch.faces()) {
    Eigen::Vector3i t;
    int c = 0;
    for (auto v : patch.fv_range(f)) t(c++) = v.idx();
    out.filled.area +=
        0.5 * (position(t(1)) - position(t(0))).cross(position(t(2)) - position(t(0))).norm();
    out.triangles.push_back(t);
    if (uvs_at_loop.size() == 0) continue;
    for (int k = 0; k < 3; ++k) {
      out.corner_uvs.push_back(t(k) < n ? Eigen::RowVector2d(uvs_at_loop.row(t(k)))
                                        : Eigen::RowVector2d(uvs_inside.row(t(k) - n)));
    }
  }
}

// Triangulates, refines and fairs one hole; nothing when it cannot be closed. Reads only
// its arguments, so the holes of a mesh are filled in parallel.
std::optional<Patch> fill_loop(const Mesh& mesh, const Eigen::MatrixXi& T,
                               const Eigen::VectorXi& face_of_triangle, const Boundary& boundary,
                               const Boundary::Loop& loop, const FillHolesOptions& options) {
  const Eigen::MatrixXd& V = mesh.V;
  const std::vector<Eigen::Vector3i> triangles = triangulate_loop(V, T, boundary, loop);
  if (triangles.empty()) return std::nullopt;
  PatchMesh patch;
  if (!build_patch(V, T, boundary, loop, triangles, options.refine, patch)) return std::nullopt;

  const int n = static_cast<int>(loop.vertices.size());
  Eigen::MatrixXd X = interior_positions(patch, n);
  if (options.fair && X.rows() > 0) X = fair_patch(V, T, boundary, loop, patch, std::move(X));

  Patch out;
  // Colours and UVs of new vertices: harmonic interpolation of the loop's values.
  Eigen::MatrixXd uvs_at_loop, uvs_inside;
  if (mesh.has_uvs()) uvs_at_loop = loop_uvs(mesh, face_of_triangle, loop);
  if (X.rows() > 0 && (mesh.has_colors() || mesh.has_uvs())) {
    const HarmonicFill harmonic(patch, n);
    if (mesh.has_colors()) out.colors = harmonic(loop_colors(mesh, loop));
    if (mesh.has_uvs()) uvs_inside = harmonic(uvs_at_loop);
  }
  add_triangles(V, loop, patch, X, uvs_at_loop, uvs_inside, out);
  out.filled.boundary_edges = n;
  out.filled.added_vertices = X.rows();
  out.filled.added_triangles = static_cast<Eigen::Index>(patch.n_faces());
  out.X = std::move(X);
  return out;
}

void validate_fill_holes(const Mesh& mesh, const FillHolesOptions& options) {
  validate_mesh(mesh, "fill_holes");
  if (mesh.F.rows() == 0) throw InvalidInput("fill_holes: the mesh has no faces (a point cloud)");
  if (options.max_hole_edges < 3 || options.max_hole_edges > 1000) {
    throw InvalidInput("fill_holes: max_hole_edges must be in [3, 1000]");
  }
  if (options.refine < 0 || options.refine > 16)
    throw InvalidInput("fill_holes: refine must be in [0, 16]");
  if (mesh.has_normals() && mesh.N.rows() != mesh.V.rows()) {
    throw InvalidInput("fill_holes: N must have one row per vertex");
  }
  if (mesh.has_colors() && mesh.C.rows() != mesh.V.rows()) {
    throw InvalidInput("fill_holes: C must have one row per vertex");
  }
  if (mesh.has_uvs() && (mesh.FUV.rows() != mesh.F.rows() || mesh.FUV.cols() != mesh.F.cols() ||
                         mesh.UV.cols() != 2)) {
    throw InvalidInput("fill_holes: UV must be #T by 2 and FUV shaped like F");
  }
}

// The loops to close, in loop order: not the longest one when it stays open, no loop through
// a non-manifold vertex, none with fewer than 3 or more than max_hole_edges edges; those
// are counted in left_open.
std::vector<const Boundary::Loop*> holes_to_fill(const Boundary& boundary,
                                                 const FillHolesOptions& options,
                                                 Eigen::Index& left_open) {
  int longest = -1;
  for (size_t l = 0; l < boundary.loops.size(); ++l) {
    if (longest < 0 || boundary.loops[l].length > boundary.loops[longest].length) longest = int(l);
  }
  std::vector<const Boundary::Loop*> holes;
  for (size_t l = 0; l < boundary.loops.size(); ++l) {
    const Boundary::Loop& loop = boundary.loops[l];
    const Eigen::Index edges = static_cast<Eigen::Index>(loop.vertices.size());
    if ((options.keep_longest_loop_open && int(l) == longest) || !loop.manifold ||
        edges > options.max_hole_edges || edges < 3) {
      ++left_open;
      continue;
    }
    holes.push_back(&loop);
  }
  return holes;
}

// What the patches add to a mesh, in its numbering.
struct Additions {
  std::vector<Eigen::Vector3d> points;     // new vertices, numbered after the mesh's
  std::vector<Eigen::Vector3i> triangles;  // global vertex indices
  std::vector<Eigen::RowVectorXd> colors;  // one per new vertex, when the mesh has colours
  std::vector<Eigen::RowVector2d> uvs;     // one per new face corner, when it has UVs
};

// Adds the patch of the loop `loop_vertices`: its new vertices after those of the mesh
// (`base` of them) and of the patches before; loop vertices keep their indices.
void add_patch(const Patch& patch, const std::vector<int>& loop_vertices, int base,
               bool with_colors, Additions& added) {
  const int n = static_cast<int>(loop_vertices.size());
  const int first_new = base + static_cast<int>(added.points.size());
  auto global = [&](int k) {
    return k < n ? loop_vertices[static_cast<size_t>(k)] : first_new + (k - n);
  };
  for (const Eigen::Vector3i& t : patch.triangles)
    added.triangles.emplace_back(global(t(0)), global(t(1)), global(t(2)));
  added.uvs.insert(added.uvs.end(), patch.corner_uvs.begin(), patch.corner_uvs.end());
  for (Eigen::Index k = 0; k < patch.X.rows(); ++k) {
    added.points.push_back(patch.X.row(k).transpose());
    if (with_colors) added.colors.push_back(patch.colors.row(k));
  }
}

// The mesh with the additions appended: new triangles padded with -1 when F has 4 columns,
// their UVs and FUV rows when the mesh has UVs, the new vertices' normals when it has normals.
Mesh with_additions(const Mesh& mesh, const Additions& added) {
  const Eigen::MatrixXd& V = mesh.V;
  Mesh out = mesh;
  const Eigen::Index added_v = static_cast<Eigen::Index>(added.points.size());
  const Eigen::Index added_f = static_cast<Eigen::Index>(added.triangles.size());
  out.V.conservativeResize(V.rows() + added_v, 3);
  for (Eigen::Index k = 0; k < added_v; ++k)
    out.V.row(V.rows() + k) = added.points[k].transpose();
  out.F.conservativeResize(mesh.F.rows() + added_f, mesh.F.cols());
  for (Eigen::Index k = 0; k < added_f; ++k) {
    out.F.row(mesh.F.rows() + k).head<3>() = added.triangles[k].transpose();
    if (mesh.F.cols() == 4) out.F(mesh.F.rows() + k, 3) = -1;
  }
  if (mesh.has_colors()) {
    out.C.conservativeResize(out.V.rows(), mesh.C.cols());
    for (Eigen::Index k = 0; k < added_v; ++k) out.C.row(V.rows() + k) = added.colors[k];
  }
  if (mesh.has_uvs()) {
    const Eigen::Index uv_base = mesh.UV.rows();
    out.UV.conservativeResize(uv_base + Eigen::Index(added.uvs.size()), 2);
    for (size_t k = 0; k < added.uvs.size(); ++k)
      out.UV.row(uv_base + Eigen::Index(k)) = added.uvs[k];
    out.FUV.conservativeResize(out.F.rows(), mesh.FUV.cols());
    for (Eigen::Index k = 0; k < added_f; ++k) {
      for (int c = 0; c < 3; ++c) out.FUV(mesh.F.rows() + k, c) = int(uv_base + 3 * k + c);
      if (mesh.FUV.cols() == 4) out.FUV(mesh.F.rows() + k, 3) = -1;
    }
  }
  if (mesh.has_normals()) {
    const Eigen::MatrixXd normals = vertex_normals(out.V, out.F);
    out.N.conservativeResize(out.V.rows(), 3);
    out.N.bottomRows(added_v) = normals.bottomRows(added_v);
  }
  return out;
}

}  // namespace

std::vector<std::vector<int>> boundary_loops(const Mesh& mesh) {
  validate_mesh(mesh, "boundary_loops");
  if (mesh.F.rows() == 0) throw InvalidInput("boundary_loops: the mesh has no faces");
  const Eigen::MatrixXi T = triangulate(mesh.F);
  std::vector<std::vector<int>> loops;
  for (BoundaryLoop& loop : head_recon::boundary_loops(T, edge_topology(T, mesh.V.rows())))
    loops.push_back(std::move(loop.vertices));
  return loops;
}

FillHolesResult fill_holes(const Mesh& mesh, const FillHolesOptions& options) {
  validate_fill_holes(mesh, options);
  Eigen::VectorXi face_of_triangle;
  const Eigen::MatrixXi T = triangulate(mesh.F, &face_of_triangle);
  const Boundary boundary = find_boundary(mesh.V, T);

  FillHolesResult result;
  const std::vector<const Boundary::Loop*> holes =
      holes_to_fill(boundary, options, result.loops_left_open);
  std::vector<std::optional<Patch>> patches(holes.size());
  parallel_for(
      static_cast<std::ptrdiff_t>(holes.size()),
      [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
        for (std::ptrdiff_t h = begin; h < end; ++h)
          patches[static_cast<size_t>(h)] =
              fill_loop(mesh, T, face_of_triangle, boundary, *holes[static_cast<size_t>(h)], options);
      },
      2);

  // Patches in loop order: new vertices appended, loop vertices keep their indices.
  Additions added;
  const int base = static_cast<int>(mesh.V.rows());
  for (size_t h = 0; h < holes.size(); ++h) {
    if (!patches[h]) {
      ++result.loops_left_open;
      continue;
    }
    add_patch(*patches[h], holes[h]->vertices, base, mesh.has_colors(), added);
    result.filled.push_back(patches[h]->filled);
  }
  result.mesh = with_additions(mesh, added);
  return result;
}

}  // namespace head_recon
