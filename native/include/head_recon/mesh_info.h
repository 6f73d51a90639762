#pragma once
// Counts and topology of a mesh or point cloud: what `head-recon info` and the add-on's
// Mesh Info report, and what a stage can check before it relies on a closed or manifold
// surface.

#include <Eigen/Core>
#include <string>

#include "head_recon/mesh.h"

namespace head_recon {

/// Counts and topology of one mesh. Edges are unordered vertex pairs of consecutive face
/// corners (a quad has 4 edges, not its diagonal).
struct MeshInfo {
  Eigen::Index n_vertices = 0;
  Eigen::Index n_faces = 0;  ///< triangles plus quads
  Eigen::Index n_triangles = 0;
  Eigen::Index n_quads = 0;
  Eigen::Index n_edges = 0;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();  ///< corner of the axis-aligned box of V
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  Eigen::Index boundary_edges = 0;      ///< edges with exactly one face
  Eigen::Index boundary_loops = 0;      ///< connected components of the boundary edges
  Eigen::Index non_manifold_edges = 0;  ///< edges with more than two faces
  /// Vertices whose faces do not form one fan: pinch ("bow-tie") vertices and vertices of
  /// non-manifold edges.
  Eigen::Index non_manifold_vertices = 0;
  Eigen::Index isolated_vertices = 0;     ///< vertices no face uses (all of a point cloud)
  Eigen::Index degenerate_faces = 0;      ///< faces that repeat a vertex
  Eigen::Index components = 0;            ///< connected components of the faces
  Eigen::Index euler_characteristic = 0;  ///< #V - #E + #F (2 for a closed sphere)
  bool is_point_cloud = false;
};

/// Counts vertices, faces, edges, boundaries, non-manifold elements and components of a
/// triangle or quad-dominant mesh (F #F by 3, or #F by 4 with -1 padding triangles) or of a
/// point cloud (F empty), over the edges of edge_topology (topology.h). Throws InvalidInput
/// if the mesh is invalid (see validate_mesh).
MeshInfo mesh_info(const Mesh& mesh);

/// The info as one JSON object whose keys are MeshInfo's field names (bbox_min and bbox_max
/// as [x, y, z]): what `head-recon info --json` prints and what the Python class MeshInfo
/// holds. indent < 0 writes one line.
std::string mesh_info_json(const MeshInfo& info, int indent = -1);

}  // namespace head_recon
