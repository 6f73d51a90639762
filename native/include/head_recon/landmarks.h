#pragma once
// Landmark files: the project's landmark JSON and the common iBUG-68 / iBUG-51 layouts
// (JSON list, menpo .ljson, NumPy .npy, CSV/text), mapped to the template's feature point
// names, and estimation of the key points a file does not contain.

#include <Eigen/Core>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/head_template.h"

namespace head_recon {

/// Named 3D landmark positions (template feature point names).
struct Landmarks {
  std::map<std::string, Eigen::Vector3d> points;
  std::string units;   ///< as stated by the file; empty when it does not say
  std::string source;  ///< the file it was read from and its layout, e.g. "a.npy (iBUG-51)"
  /// Names whose positions were estimated by complete_key_points, not read.
  std::vector<std::string> estimated;
};

/// Reads landmarks from path; the layout follows the extension and the content:
/// - .json with `"format": "head_recon.landmarks"`: the project's file, `{"format",
///   "version": 1, "units", "points": {"<name>": [x, y, z]}}`; names must be the template's.
/// - .json holding a list of [x, y, z]: iBUG-68 (68 rows) or its 51 inner points (51 rows,
///   iBUG-68 indices 17-67), in iBUG order.
/// - .ljson (or .json with `landmarks` / `groups`): menpo's landmark JSON, versions 1
///   (`groups` list of `{"landmarks": [{"point": [...]}]}`), 2 (`landmarks.points`) and 3
///   (`groups` object; exactly one group must hold 68 or 51 points); 3D points only.
/// - .npy: float32 or float64, little-endian, shape 68 by 3 or 51 by 3 (C or Fortran order).
/// - .csv / .txt: one landmark a line, `x, y, z` in iBUG order (68 or 51 lines) or
///   `label, x, y, z` with a template name or an iBUG-68 index as label; commas, semicolons
///   or white space separate; an optional header line; '#' starts a comment.
/// iBUG indices map to names through t.ibug68.
/// Throws InvalidInput (one line naming the file) for a missing or unreadable file, an
/// unsupported extension or layout, malformed content, no points, a count other than 68 or
/// 51 for the iBUG layouts, NaN/Inf, 2D points, the same name or iBUG index twice, two
/// names at the same position (except the pairs that meet on a closed mouth or a shut eye:
/// iBUG-68 61/67, 62/66, 63/65, 37/41, 38/40, 43/47, 44/46), names the template does not know (listing the first valid
/// ones), or an iBUG index the template has no name for.
Landmarks load_landmarks(const std::string& path, const HeadTemplate& t);

/// Writes landmarks in the project's JSON layout (names sorted). Throws InvalidInput if a
/// position is not finite or the file cannot be written.
void save_landmarks(const std::string& path, const Landmarks& landmarks);

/// Adds every key point of t that is missing from landmarks but has `estimate_from`: the
/// least-squares similarity (scale, rotation, translation; Eigen::umeyama, in 3D, so the
/// landmarks may be in any pose) mapping the template positions of its estimate_from points
/// onto their given positions, applied to its template position. Estimated names are
/// appended to `estimated`; given points are kept as they are.
/// Throws InvalidInput naming the points: a key point missing with no estimate_from, or
/// whose estimate_from points are not all given, or whose estimate_from points (template
/// or given) are collinear or coincide; a landmark name the template does not know.
Landmarks complete_key_points(const Landmarks& landmarks, const HeadTemplate& t);

/// What check_landmark_layout accepts; fractions are of the face size (the bounding-box
/// diagonal of the given landmarks' template positions).
struct LandmarkChecks {
  /// Largest RMS residual of the best similarity from the landmarks onto the template's
  /// positions. Careful placement on real faces gives 2-5%; a wrong order or names give
  /// more. > 0.
  double max_rms_fraction = 0.12;
  /// Mirrored when the best reflection's RMS is below this times the best rotation's...
  double mirror_ratio = 0.6;
  /// ...and the rotation's RMS is above this fraction (placement noise alone is not judged).
  double noise_fraction = 0.03;
  /// Two landmarks (other than the pairs that meet on a closed mouth or a shut eye:
  /// iBUG-68 61/67, 62/66, 63/65, 37/41, 38/40, 43/47, 44/46) closer than this fraction of
  /// their template distance (at the similarity's scale) are misplaced or duplicated.
  double min_separation_fraction = 0.05;
};

/// Checks, before any expensive stage, that the landmarks can be a face in the template's
/// layout (landmarks the template does not know are ignored; fewer than 3 are not judged):
/// not mirrored (left and right swapped, judged with 4 or more points), no two landmarks
/// near-coincident relative to their distance on the template (except the pairs that meet),
/// and an RMS residual of the best similarity within checks.max_rms_fraction.
/// Throws InvalidInput "<landmarks.source>: ..." saying what to fix.
void check_landmark_layout(const Landmarks& landmarks, const HeadTemplate& t,
                           const LandmarkChecks& checks = {});

/// Names of the landmark pairs that meet on a closed mouth (inner lips: iBUG-68 61/67,
/// 62/66, 63/65), at the mouth's corners (the outer and inner lip corner, 48/60 and 54/64,
/// one point on many faces and in files that mark a corner once) or on a shut eye (lids:
/// 37/41, 38/40, 43/47, 44/46), in both orders; the template's names of those iBUG-68
/// points (pairs the template lacks are left out).
std::set<std::pair<std::string, std::string>> meeting_pairs(const HeadTemplate& t);

}  // namespace head_recon
