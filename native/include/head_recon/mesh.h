#pragma once
// The mesh and point-cloud container shared by all stages. Plain Eigen matrices, so the
// same data crosses to Python as NumPy arrays without conversion code per stage.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace head_recon {

/// A triangle or quad-dominant polygon mesh, or a point cloud (no faces).
///
/// Faces: #F by 3 (triangles) or #F by 4 (quads). In a 4-column matrix a triangle has -1
/// in its last column. Texture coordinates are per corner, as in OBJ: UV is #T by 2 and
/// FUV has the shape of F with indices into UV (-1 where F has -1). Optional matrices are
/// empty (0 rows) when absent.
struct Mesh {
  Eigen::MatrixXd V;    ///< #V by 3 positions
  Eigen::MatrixXi F;    ///< #F by 3 or #F by 4 vertex indices (0-based)
  Eigen::MatrixXd N;    ///< #V by 3 vertex normals, or empty
  Eigen::MatrixXd C;    ///< #V by 3 vertex colours in [0, 1], or empty
  Eigen::MatrixXd UV;   ///< #T by 2 texture coordinates, or empty
  Eigen::MatrixXi FUV;  ///< same shape as F: indices into UV, or empty

  bool is_point_cloud() const { return F.rows() == 0; }
  bool has_normals() const { return N.rows() > 0; }
  bool has_colors() const { return C.rows() > 0; }
  bool has_uvs() const { return UV.rows() > 0 && FUV.rows() > 0; }
};

/// Number of corners of face f (3 or 4).
inline int face_size(const Eigen::MatrixXi& F, Eigen::Index f) {
  return (F.cols() == 4 && F(f, 3) >= 0) ? 4 : 3;
}

/// Triangle list of a triangle or quad-dominant face matrix: quads are split along the
/// diagonal 0-2. Returns #T by 3. If face_of_triangle is given, it receives the source
/// face of every triangle (#T).
Eigen::MatrixXi triangulate(const Eigen::MatrixXi& F, Eigen::VectorXi* face_of_triangle = nullptr);

/// Per-vertex area-weighted normals of a triangle mesh (#V by 3, unit length; zero for
/// isolated vertices). F may be quad-dominant. Throws InvalidInput for the problems
/// validate_mesh rejects.
Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

/// The largest coordinate magnitude a mesh may hold: squared distances and sums of them
/// stay far from overflow (1e15 m is beyond any scan in any unit).
constexpr double kMaxCoordinate = 1e15;

/// Throws InvalidInput (naming `what`) if V is empty, not #V by 3, holds NaN/Inf or a
/// coordinate beyond +-kMaxCoordinate, or F holds indices outside [0, #V) or has a column
/// count other than 3 or 4.
void validate_mesh(const Mesh& mesh, const std::string& what);

/// Throws InvalidInput (naming `what`) if every vertex is at one point (zero extent) or, for
/// a mesh with faces, if every face has zero area (all degenerate): such input has no
/// surface to fit or measure, and queries against it would visit every face.
void check_extent(const Mesh& mesh, const std::string& what);

}  // namespace head_recon
