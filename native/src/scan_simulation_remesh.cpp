// isotropic_remesh (scan_simulation.h) over CGAL's Polygon_mesh_processing. Compiled in the
// CGAL object library: CGAL's usage requirements (-frounding-math) stay out of the rest.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/scan_simulation.h"

namespace head_recon {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;

}  // namespace

Mesh isotropic_remesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double edge_length,
                      int iterations) {
  Mesh input;
  input.V = V;
  input.F = F;
  validate_mesh(input, "isotropic_remesh");
  if (F.rows() == 0) throw InvalidInput("isotropic_remesh: the mesh has no faces");
  if (!(edge_length > 0) || !std::isfinite(edge_length))
    throw InvalidInput("isotropic_remesh: edge_length must be a positive number");
  if (iterations < 1) throw InvalidInput("isotropic_remesh: iterations must be >= 1");

  const Eigen::MatrixXi T = triangulate(F);
  SurfaceMesh mesh;
  std::vector<SurfaceMesh::Vertex_index> vertex(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    vertex[static_cast<std::size_t>(v)] = mesh.add_vertex(Point(V(v, 0), V(v, 1), V(v, 2)));
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const SurfaceMesh::Face_index f = mesh.add_face(vertex[static_cast<std::size_t>(T(t, 0))],
                                                    vertex[static_cast<std::size_t>(T(t, 1))],
                                                    vertex[static_cast<std::size_t>(T(t, 2))]);
    if (f == SurfaceMesh::null_face())
      throw InvalidInput("isotropic_remesh: triangle " + std::to_string(t) +
                         " makes the mesh non-manifold or inconsistently oriented");
  }
  CGAL::Polygon_mesh_processing::isotropic_remeshing(
      faces(mesh), edge_length, mesh,
      CGAL::parameters::number_of_iterations(static_cast<unsigned>(iterations)));
  mesh.collect_garbage();

  // Vertices that lie on a face, renumbered in CGAL's order.
  std::vector<int> id(mesh.number_of_vertices(), -1);
  int used = 0;
  for (SurfaceMesh::Vertex_index v : mesh.vertices())
    if (!mesh.is_isolated(v)) id[v.idx()] = used++;
  Mesh out;
  out.V.resize(used, 3);
  for (SurfaceMesh::Vertex_index v : mesh.vertices()) {
    if (id[v.idx()] < 0) continue;
    const Point& p = mesh.point(v);
    out.V.row(id[v.idx()]) << p.x(), p.y(), p.z();
  }
  out.F.resize(static_cast<Eigen::Index>(mesh.number_of_faces()), 3);
  Eigen::Index row = 0;
  for (SurfaceMesh::Face_index f : mesh.faces()) {
    int k = 0;
    for (SurfaceMesh::Vertex_index v : vertices_around_face(mesh.halfedge(f), mesh))
      if (k < 3) out.F(row, k++) = id[v.idx()];
    ++row;
  }
  return out;
}

}  // namespace head_recon
