#pragma once
// Scan simulation: a complete head (the truth) turned into what a scanner gives of it, for
// benchmarks and the validation. The surface a rig of sensors sees (an unoccluded ray to a
// sensor, met at less than max_incidence_deg from the normal) inside the crop planes is kept
// as a manifold piece, re-tessellated to its own edge length, holed, given noise along the
// normals and, if asked, sampled as a point cloud. Every length is in the head's units
// (options and results alike); the rig presets assume the head's frame has y up, the face
// towards +z and the subject's left towards +x.

#include <Eigen/Core>
#include <cstdint>

#include "head_recon/mesh.h"

namespace head_recon {

/// Preset sensor rigs (scan_rig).
enum class ScanRig {
  /// Five sensors: in front, 35 degrees to either side (yaw) and 25 degrees above and below
  /// (pitch). The face and the front of the cheeks; no ears, little under the chin.
  front,
  /// The front rig plus sensors at 60 and 85 degrees to either side, two at 50 degrees to
  /// either side and 40 below, and one 55 degrees below the front: the cheeks up to and
  /// including the ears, under the jaw and the upper neck.
  ear_to_ear,
};

/// Unit directions (#S by 3) from the head towards the sensors of a preset rig, in a frame
/// with y up, the face towards +z and the subject's left towards +x.
Eigen::MatrixXd scan_rig(ScanRig rig);

struct ScanSimulationOptions {
  /// #S by 3: the direction from rig_centre towards each sensor (any length, normalised
  /// here). At least one row.
  Eigen::MatrixXd sensor_directions = scan_rig(ScanRig::front);
  /// The point the sensors look at (head units); used when sensor_distance > 0.
  Eigen::Vector3d rig_centre = Eigen::Vector3d::Zero();
  /// Distance of every sensor from rig_centre (head units); 0 puts the sensors infinitely
  /// far, so every vertex looks along the sensor's direction.
  double sensor_distance = 0.0;
  /// A sensor sees a vertex when the ray from the vertex to the sensor meets no surface and
  /// the vertex normal is less than this (degrees, in (0, 90]) from that ray.
  double max_incidence_deg = 80.0;
  /// #C by 3 points and #C by 3 normals of crop planes: a vertex is kept where
  /// (vertex - point) . normal >= 0 for every plane (behind the jaw, under the chin).
  Eigen::MatrixXd crop_points = Eigen::MatrixXd(0, 3);
  Eigen::MatrixXd crop_normals = Eigen::MatrixXd(0, 3);
  /// #H by 3 hole centres and #H radii (head units). Each centre moves to the nearest vertex
  /// of the re-tessellated scan; the scan's vertices within the radius of it are removed.
  Eigen::MatrixXd hole_centres = Eigen::MatrixXd(0, 3);
  Eigen::VectorXd hole_radii = Eigen::VectorXd(0);
  /// Target edge length of the scan's own tessellation (isotropic_remesh; head units). 0
  /// keeps the truth's faces.
  double edge_length = 0.0;
  /// Iterations of isotropic_remesh (>= 1).
  int remesh_iterations = 3;
  /// In [0, 3]. k > 0: remesh to 2^k edge_length, then k levels of Loop subdivision with
  /// every vertex moved to its closest point on the head: about the same edges, at a quarter
  /// of the remeshing time per level (isotropic_remesh costs about 1 s per 40k triangles).
  int refine_levels = 0;
  /// Standard deviation of the Gaussian noise along the normal (head units): of every vertex
  /// of a mesh, of every point of a cloud.
  double noise = 0.0;
  /// > 0: the scan is a point cloud of this many points drawn uniformly by area from the
  /// holed surface, each with the unit normal of its triangle.
  Eigen::Index cloud_points = 0;
  /// Seed of the noise and the cloud's samples: the same scan for the same seed.
  std::uint64_t seed = 1;
};

struct SimulatedScan {
  /// The scan: a triangle mesh (the truth's faces when edge_length is 0) with F #F by 3 or 4,
  /// or a point cloud (F 0 by 3) with N, #V by 3 unit normals.
  Mesh scan;
  /// Ascending ids of the truth vertices the scan covers before the holes: the vertices of
  /// the visible, cropped manifold piece (truth -> result is measured over these).
  Eigen::VectorXi covered;
  Eigen::Index seen_vertices = 0;  ///< truth vertices some sensor sees (before the crop)
  Eigen::Index holes_punched = 0;  ///< holes that removed at least one vertex
  double remesh_seconds = 0.0;     ///< wall time of isotropic_remesh (without the refinement)
  double seconds = 0.0;            ///< wall time of the whole simulation
};

/// Simulates a scan of the head (V #V by 3, F #F by 3 triangles or #F by 4 quad-dominant
/// with -1 padding; outward normals): the vertices some sensor sees, inside every crop
/// plane, keep the faces all of whose corners they are; faces at non-manifold edges and
/// at bow-tie vertices (more than two boundary edges) are dropped until none is left and
/// the largest connected piece stays (`covered`). That piece is re-tessellated (edge_length
/// > 0, refine_levels), holed (then the largest manifold piece again), given noise and, for
/// a cloud, sampled. Throws InvalidInput if the mesh is invalid or has no faces, an option is out
/// of range or mis-shaped (the message names it), or nothing is left of the head.
SimulatedScan simulate_scan(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const ScanSimulationOptions& options = {});

/// CGAL's isotropic remeshing (Polygon_mesh_processing::isotropic_remeshing) of a manifold
/// triangle or quad-dominant mesh with borders to edges of about edge_length (head units):
/// splits, collapses, flips and tangential relaxation, each pass projecting onto the input;
/// border vertices stay on the border. Returns a triangle mesh. Throws InvalidInput for an
/// invalid mesh, a non-manifold one, edge_length <= 0 or iterations < 1.
Mesh isotropic_remesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double edge_length,
                      int iterations);

}  // namespace head_recon
