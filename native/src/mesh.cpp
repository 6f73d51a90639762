#include "head_recon/mesh.h"

#include <Eigen/Geometry>
#include <cmath>
#include <sstream>

#include "head_recon/exceptions.h"

namespace head_recon {

Eigen::MatrixXi triangulate(const Eigen::MatrixXi& F, Eigen::VectorXi* face_of_triangle) {
  if (F.cols() == 3) {
    if (face_of_triangle) face_of_triangle->setLinSpaced(F.rows(), 0, static_cast<int>(F.rows()) - 1);
    return F;
  }
  Eigen::Index count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) count += face_size(F, f) - 2;
  Eigen::MatrixXi T(count, 3);
  if (face_of_triangle) face_of_triangle->resize(count);
  Eigen::Index t = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    T.row(t) << F(f, 0), F(f, 1), F(f, 2);
    if (face_of_triangle) (*face_of_triangle)[t] = static_cast<int>(f);
    ++t;
    if (face_size(F, f) == 4) {
      T.row(t) << F(f, 0), F(f, 2), F(f, 3);
      if (face_of_triangle) (*face_of_triangle)[t] = static_cast<int>(f);
      ++t;
    }
  }
  return T;
}

Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Mesh check;
  check.V = V;
  check.F = F;
  validate_mesh(check, "vertex_normals");
  const Eigen::MatrixXi T = triangulate(F);
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d a = V.row(T(t, 0)), b = V.row(T(t, 1)), c = V.row(T(t, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // length = twice the area
    for (int k = 0; k < 3; ++k) N.row(T(t, k)) += n.transpose();
  }
  for (Eigen::Index v = 0; v < N.rows(); ++v) {
    const double len = N.row(v).norm();
    if (len > 0) N.row(v) /= len;
  }
  return N;
}

void validate_mesh(const Mesh& mesh, const std::string& what) {
  if (mesh.V.rows() == 0) throw InvalidInput(what + ": no vertices (empty input)");
  if (mesh.V.cols() != 3) {
    std::ostringstream msg;
    msg << what << ": vertices must be #V by 3, got " << mesh.V.rows() << " by " << mesh.V.cols();
    throw InvalidInput(msg.str());
  }
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.V(v, k))) {
        std::ostringstream msg;
        msg << what << ": vertex " << v << " has a non-finite coordinate (NaN or Inf)";
        throw InvalidInput(msg.str());
      }
      if (std::abs(mesh.V(v, k)) > kMaxCoordinate) {
        std::ostringstream msg;
        msg << what << ": vertex " << v << " has the coordinate " << mesh.V(v, k)
            << ", beyond +-" << kMaxCoordinate
            << " (distances would overflow; check the file's units or its numbers)";
        throw InvalidInput(msg.str());
      }
    }
  }
  if (mesh.F.rows() == 0) return;
  if (mesh.F.cols() != 3 && mesh.F.cols() != 4) {
    std::ostringstream msg;
    msg << what << ": faces must have 3 or 4 columns, got " << mesh.F.cols();
    throw InvalidInput(msg.str());
  }
  const int n = static_cast<int>(mesh.V.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int corners = face_size(mesh.F, f);
    for (int k = 0; k < corners; ++k) {
      const int i = mesh.F(f, k);
      if (i < 0 || i >= n) {
        std::ostringstream msg;
        msg << what << ": face " << f << " refers to vertex " << i << ", outside 0.." << n - 1;
        throw InvalidInput(msg.str());
      }
    }
  }
}

void check_extent(const Mesh& mesh, const std::string& what) {
  if (mesh.V.rows() == 0) return;
  const Eigen::RowVector3d size = mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff();
  if (!(size.maxCoeff() > 0)) {
    std::ostringstream msg;
    msg << what << ": all " << mesh.V.rows() << " vertices are at one point (zero extent)";
    throw InvalidInput(msg.str());
  }
  if (mesh.F.rows() == 0) return;
  const Eigen::MatrixXi T = triangulate(mesh.F);
  // Zero area relative to the extent: products of coordinates round below this.
  const double tiny = 1e-24 * size.squaredNorm();
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d a = mesh.V.row(T(t, 0)), b = mesh.V.row(T(t, 1)), c = mesh.V.row(T(t, 2));
    if ((b - a).cross(c - a).norm() > tiny) return;
  }
  std::ostringstream msg;
  msg << what << ": every one of the " << mesh.F.rows()
      << " faces has zero area (degenerate: its corners coincide or lie on one line)";
  throw InvalidInput(msg.str());
}

}  // namespace head_recon
