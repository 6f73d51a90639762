#pragma once
// The generic head as a template: its mesh plus the named data the fitting stages need
// (feature points and their drivers, registration landmarks, back-of-head points, vertex
// groups, the vertex mirror map, iBUG-68 names). Everything is read from a template JSON
// (blend_templates/README.md documents every field), so a user's own base mesh with its
// own JSON works the same way: no stage assumes the default head's vertex ids.

#include <Eigen/Core>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "head_recon/mesh.h"

namespace head_recon {

/// One named feature point of the template, bound to a mesh vertex.
struct FeaturePoint {
  std::string name;
  int index = -1;       ///< position in HeadTemplate::points (the JSON's `index`)
  int vertex = -1;      ///< the mesh vertex it is bound to
  bool key = false;     ///< placed by the user (true) or derived from key points (false)
  std::string side;     ///< "left" (x > 0), "right" (x < 0) or "mid"
  std::string region;   ///< e.g. "face", "eyelids", "upper_lip"
  std::string mirror;   ///< name of the mirror point (itself for midline points)
  int ibug68 = -1;      ///< iBUG-68 index, or -1
  bool ibug51 = false;  ///< has an iBUG-51 equivalent (iBUG-68 index 17-67)
  /// Non-key points: the two key points driving it in the front view (x, y) and in the
  /// side view (z, y) by the map of thesis eq. 3.2. Empty strings for key points.
  std::array<std::string, 2> front_drivers, side_drivers;
  /// Key points only: the key points it is estimated from when a landmark file lacks it
  /// (empty: cannot be estimated).
  std::vector<std::string> estimate_from;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< the vertex's position in the mesh
};

/// One virtual back-of-head point (thesis 3.5, fig. 3.9), extra to the feature points.
struct BackPoint {
  std::string name;
  int index = -1;
  int vertex = -1;
  std::string reference;  ///< the feature point it is placed relative to (forehead_center)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< the vertex's position in the mesh
};

/// The template's lip data (blend_templates/README.md, "Lip contours, masks and regions").
struct LipData {
  /// `lip_contours.upper_lip` / `lower_lip`: vertex ids on the upper lip's lower edge and
  /// the lower lip's upper edge, sorted by x.
  std::vector<int> contour_upper, contour_lower;
  /// `lip_contours.window`: the contour search window in cylindrical coordinates
  /// (u = atan2(x, z), v = y); has_window false when absent.
  bool has_window = false;
  double u_min = 0, u_max = 0, v_min = 0, v_max = 0;
  /// `lip_contours.window_from`: the feature points the window is computed from.
  std::vector<std::string> window_from;
  /// `lip_frames.upper` / `lower`: the lip mask frames as feature point names.
  std::vector<std::string> frame_upper, frame_lower;
  /// `lip_regions.upper_lip` / `lower_lip`: vertices labelled upper and lower lip.
  std::vector<int> region_upper, region_lower;
};

/// One eye's lids in a template (blend_templates/README.md, "Lid margins and regions").
struct EyeLids {
  /// `lid_margins.<eye>.upper_lid` / `lower_lid`: vertex ids on the upper lid's lower edge
  /// and the lower lid's upper edge (the slit between them), sorted by x, paired by
  /// position (upper i above lower i); the eye corners are not in them.
  std::vector<int> margin_upper, margin_lower;
  /// `lid_regions.<eye>.upper_lid` / `lower_lid`: the vertices the rough fit moves as upper
  /// and lower lid (RegionLabel kUpperLid, kLowerLid).
  std::vector<int> region_upper, region_lower;
};

/// The template's eyelid data: the subject's left eye (x > 0) and right eye.
struct LidData {
  EyeLids left, right;

  /// Every margin vertex of both eyes, upper and lower.
  std::vector<int> margins() const;
};

/// A loaded template. Point order is the JSON's `index` order.
struct HeadTemplate {
  std::string json_path;  ///< the template JSON it was read from
  std::string units;      ///< e.g. "m"; empty when the JSON does not say
  Mesh mesh;
  std::map<std::string, std::vector<int>> vertex_groups;  ///< sorted vertex ids per group
  std::vector<FeaturePoint> points;                       ///< points[i].index == i
  std::map<std::string, int> point_index;                 ///< name -> index into points
  std::vector<std::string> registration_landmarks;        ///< key point names, >= 3
  std::vector<BackPoint> back_points;                     ///< empty when the JSON has none
  std::map<int, std::string> ibug68;                      ///< iBUG-68 index -> feature point name
  Eigen::VectorXi vertex_mirror;  ///< #V mirror vertex ids, or empty when absent
  /// Lip data of thesis 3.6.1-3.6.3 (`lip_contours`, `lip_frames`, `lip_regions`); every
  /// part empty when the JSON does not have it.
  LipData lips;
  /// Eyelid data (`lid_margins`, `lid_regions`); every part empty when the JSON does not
  /// have it (a template with closed eyes).
  LidData lids;

  /// Index of the point called name. Throws InvalidInput naming the point and the file.
  int index_of(const std::string& name) const;
  /// Whether a point of that name exists.
  bool has_point(const std::string& name) const { return point_index.count(name) > 0; }
  /// #points by 3 template positions, row i for points[i].
  Eigen::MatrixXd positions() const;
  /// Indices of the key points, ascending.
  std::vector<int> key_indices() const;
};

/// Reads a template: dir_or_json is a template JSON file, or a directory holding
/// `generic_head.json`. The mesh named by the JSON's `mesh` field is read relative to the
/// JSON's directory (any format load_mesh reads).
///
/// Required fields: `format` ("head_recon.template"), `version` (1), `mesh`,
/// `feature_points`, `registration_landmarks`. Optional: `units`, `vertex_groups`,
/// `back_of_head_points`, `vertex_mirror`, `ibug68` (otherwise built from the points'
/// `ibug68` fields; when present it must agree with them), `lip_contours`, `lip_frames`,
/// `lip_regions`, `lid_margins`, `lid_regions` (each part optional; names must be feature
/// points, ids in range).
/// Other fields are ignored. Any number of key points is accepted as long as every
/// registration landmark (at least 3) is one; every non-key point needs drivers.
///
/// Throws InvalidInput with one line naming the file and the field for: a missing or
/// unreadable file, malformed JSON, a missing required field or a field of the wrong
/// type, duplicate point names, indices that are not 0..n-1, a vertex id out of range
/// of the mesh, two points on one vertex, a stored `position` that is not its vertex's,
/// a mirror that names an unknown point or is not mutual, drivers that name an unknown
/// or non-key point (or the same point twice), `estimate_from` naming an unknown or
/// non-key point, a registration landmark that is not a key point, a vertex_mirror that
/// is not an involution of the right length, a vertex in both the upper and the lower lid
/// margin or region; load_mesh's errors for the mesh, as field 'mesh' (made printable: the
/// name comes from the JSON).
HeadTemplate load_template(const std::string& dir_or_json);

}  // namespace head_recon
