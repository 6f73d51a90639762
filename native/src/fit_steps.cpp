#include "head_recon/fit_steps.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <queue>
#include <sstream>

#include <Eigen/Geometry>

#include "head_recon/decimate.h"
#include "head_recon/distance.h"
#include "head_recon/exceptions.h"
#include "head_recon/rbf.h"
#include "head_recon/topology.h"

namespace head_recon {
namespace {

std::string mm(double metres) {
  std::ostringstream s;
  s.precision(3);
  s << metres * 1000 << " mm";
  return s.str();
}

/// "1000 times" style factor for a message.
std::string times(double factor) {
  std::ostringstream s;
  if (factor < 10) {
    s.precision(2);
    s << factor;
  } else {
    s << std::llround(factor);
  }
  s << " times";
  return s.str();
}

/// Throws InvalidInput("fit: <step> needs <what> ...") unless ok.
void require(bool ok, const char* step, const char* what) {
  if (!ok) throw InvalidInput(std::string("fit: ") + step + " needs " + what + " (an earlier step writes it)");
}

/// Metres in one unit of a length unit's name (m, cm, mm, in, ft and their long forms,
/// case-insensitive); 0 for a name it does not know.
double metres_per_unit(std::string units) {
  std::transform(units.begin(), units.end(), units.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const std::pair<double, std::vector<std::string>> known[] = {
      {1.0, {"m", "metre", "metres", "meter", "meters"}},
      {0.01, {"cm", "centimetre", "centimetres", "centimeter", "centimeters"}},
      {0.001, {"mm", "millimetre", "millimetres", "millimeter", "millimeters"}},
      {0.0254, {"in", "inch", "inches"}},
      {0.3048, {"ft", "foot", "feet"}}};
  for (const auto& [metres, names] : known)
    if (std::find(names.begin(), names.end(), units) != names.end()) return metres;
  return 0;
}

/// Checks the registration scale (scan units -> template units) against the units the
/// landmark file states: a real head is within `factor` of the generic's size, so a
/// factor beyond that means the stated units are not the data's (mm vs m is 1000).
void check_stated_units(const Landmarks& landmarks, const HeadTemplate& t, double scale, double factor) {
  if (landmarks.units.empty()) return;
  const double stated = metres_per_unit(landmarks.units);
  const std::string file = landmarks.source.empty() ? "the landmarks" : landmarks.source;
  if (stated == 0)
    throw InvalidInput("fit: " + file + ": unknown units '" + landmarks.units +
                       "'; use m, cm, mm, in or ft, or leave 'units' out");
  const double generic = metres_per_unit(t.units);
  if (generic == 0) return;
  // The face in metres if the data were in the stated units, relative to the generic's.
  const double ratio = stated / (scale * generic);
  if (ratio <= factor && ratio >= 1.0 / factor) return;
  std::string guess;
  double best = 0;
  for (const char* u : {"m", "cm", "mm", "in"}) {
    const double r = metres_per_unit(u) / (scale * generic);
    const double closeness = std::min(r, 1 / r);
    if (closeness > best) best = closeness, guess = u;
  }
  throw InvalidInput("fit: " + file + " says units '" + landmarks.units + "' but its face is " +
                     times(ratio > 1 ? ratio : 1 / ratio) + (ratio > 1 ? " larger" : " smaller") +
                     " than a head in " + landmarks.units + ": the scan and landmarks look like " +
                     guess + "; correct 'units' or rescale them");
}

/// The scan registered on the landmarks must be of a head's size: `factor` off means the
/// scan and the landmarks are in different units or frames. (A similarity scales every
/// extent alike.)
void check_head_size(const Mesh& scan, const HeadTemplate& t, double scale, double factor) {
  const double head = (t.mesh.V.colwise().maxCoeff() - t.mesh.V.colwise().minCoeff()).norm();
  const double extent = scale * (scan.V.colwise().maxCoeff() - scan.V.colwise().minCoeff()).norm();
  const double ratio = extent / head;
  if (ratio < 1.0 / factor || ratio > factor)
    throw InvalidInput("fit: registered on the landmarks, the scan is " + times(ratio > 1 ? ratio : 1 / ratio) +
                       (ratio > 1 ? " larger" : " smaller") +
                       " than a head: the scan and the landmarks are in different units or frames");
}

/// The template's facial groups: the surface a front scan shows and the fit pulls onto it.
constexpr const char* kFacialGroups[] = {"face", "upper_lip", "lower_lip", "eyelids"};

bool is_facial(const std::string& region) {
  return std::find(std::begin(kFacialGroups), std::end(kFacialGroups), region) != std::end(kFacialGroups);
}

/// Template groups inside the head, never matched to a scan: no scanner sees them.
constexpr const char* kInteriorGroups[] = {"mouth_bag", "eye_socket"};

/// 1 for the vertices of the template's vertex groups `groups` (those it has), else 0.
template <typename Names>
Eigen::VectorXi group_mask(const HeadTemplate& t, const Names& groups) {
  Eigen::VectorXi mask = Eigen::VectorXi::Zero(t.mesh.V.rows());
  for (const auto& group : groups) {
    const auto it = t.vertex_groups.find(group);
    if (it == t.vertex_groups.end()) continue;
    for (int v : it->second) mask[v] = 1;
  }
  return mask;
}

/// state.fitted: every template vertex but the interior groups and the inherited ones.
const Eigen::VectorXi& fitted_of(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  if (state.fitted.size() == 0) {
    for (const std::string& group : options.inherit_groups)
      if (!t.vertex_groups.count(group))
        throw InvalidInput("fit: inherit_groups names '" + group + "', which is not a vertex group of " +
                           t.json_path);
    std::vector<std::string> unfitted(std::begin(kInteriorGroups), std::end(kInteriorGroups));
    unfitted.insert(unfitted.end(), options.inherit_groups.begin(), options.inherit_groups.end());
    state.fitted = Eigen::VectorXi::Ones(t.mesh.V.rows()) - group_mask(t, unfitted);
  }
  return state.fitted;
}

/// Indices into `constraints` (feature-point indices) of the face outline, iBUG 0 to 16 in
/// order: the constraints that slide along the jaw line.
std::vector<int> outline_chain(const HeadTemplate& t, const std::vector<int>& constraints) {
  std::vector<int> chain;
  for (int i = 0; i <= 16; ++i) {
    const auto name = t.ibug68.find(i);
    if (name == t.ibug68.end()) continue;
    const int index = t.index_of(name->second);
    const auto at = std::find(constraints.begin(), constraints.end(), index);
    if (at != constraints.end()) chain.push_back(static_cast<int>(at - constraints.begin()));
  }
  return chain;
}

/// state.facial, found from the template's facial groups (face, lips, eyelids) when empty.
const Eigen::VectorXi& facial_of(FitState& state, const HeadTemplate& t) {
  if (state.facial.size() == 0) {
    state.facial = group_mask(t, kFacialGroups);
    if (state.facial.sum() == 0)
      throw InvalidInput(t.json_path + ": vertex_groups has no 'face' group (the facial region to fit)");
  }
  return state.facial;
}

/// Median length of the edges between facial vertices of the template once subdivided
/// `levels` times (each level halves an edge), in generic units.
double facial_edge_length(const HeadTemplate& t, const Eigen::VectorXi& facial, int levels) {
  std::vector<double> lengths;
  const Eigen::MatrixXi ends = edge_topology(t.mesh.F, t.mesh.V.rows()).ends;
  for (Eigen::Index e = 0; e < ends.rows(); ++e) {
    const int a = ends(e, 0), b = ends(e, 1);
    if (facial[a] && facial[b]) lengths.push_back((t.mesh.V.row(a) - t.mesh.V.row(b)).norm());
  }
  if (lengths.empty()) throw InvalidInput(t.json_path + ": the template's facial region has no edge");
  std::nth_element(lengths.begin(), lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2), lengths.end());
  return std::ldexp(lengths[lengths.size() / 2], -levels);
}

/// Region label of every template vertex (thesis 3.6.3): lower lip 0, upper lip 1, lower
/// lid 3, upper lid 4, else 2. An eye's lids are regions of their own only while the
/// feature points' targets (#points by 3) keep its slit open: every upper-margin point at
/// least a quarter of the generic's opening above its lower partner (along the generic's
/// opening). Where they close or cross the slit (a shut eye, landmarks where the lids meet)
/// both lids of that eye follow the field of all centres, which moves them together.
Eigen::VectorXi lip_regions(const HeadTemplate& t, const Eigen::MatrixXd& targets) {
  Eigen::VectorXi region = Eigen::VectorXi::Constant(t.mesh.V.rows(), kElsewhere);
  for (int v : t.lips.region_lower) region[v] = kLowerLip;
  for (int v : t.lips.region_upper) region[v] = kUpperLip;
  std::map<int, int> point_at;  // vertex -> feature point
  for (const FeaturePoint& p : t.points) point_at[p.vertex] = p.index;
  for (const EyeLids* eye : {&t.lids.left, &t.lids.right}) {
    bool open = eye->margin_upper.size() == eye->margin_lower.size();
    for (size_t i = 0; open && i < eye->margin_upper.size(); ++i) {
      const auto up = point_at.find(eye->margin_upper[i]), down = point_at.find(eye->margin_lower[i]);
      if (up == point_at.end() || down == point_at.end()) continue;
      const Eigen::RowVector3d opening = t.mesh.V.row(up->first) - t.mesh.V.row(down->first);
      open = (targets.row(up->second) - targets.row(down->second)).dot(opening) >= 0.25 * opening.squaredNorm();
    }
    if (!open) continue;
    for (int v : eye->region_lower) region[v] = kLowerLid;
    for (int v : eye->region_upper) region[v] = kUpperLid;
  }
  return region;
}

/// The rows `rows` of M, in order.
template <typename Ids>
Eigen::MatrixXd select_rows(const Eigen::MatrixXd& M, const Ids& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), M.cols());
  for (size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = M.row(rows[i]);
  return out;
}

/// The points of a cloud (scan frame) within options.margin of the bounding box of the
/// template's fitted vertices, registered on the landmarks: the octree spans them alone
/// (not a torso or a room), so its cells are finer for the same depth. Throws InvalidInput
/// for fewer than min_points.
std::vector<Eigen::Index> cloud_at_head(const Mesh& cloud, const HeadTemplate& t, const Eigen::VectorXi& fitted,
                                        const Similarity& to_generic, const CloudCropOptions& options) {
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index v = 0; v < fitted.size(); ++v)
    if (fitted[v]) {
      lo = lo.cwiseMin(t.mesh.V.row(v));
      hi = hi.cwiseMax(t.mesh.V.row(v));
    }
  lo.array() -= options.margin;
  hi.array() += options.margin;
  const Eigen::MatrixXd in_generic = to_generic.apply(cloud.V);
  std::vector<Eigen::Index> used;
  for (Eigen::Index i = 0; i < in_generic.rows(); ++i)
    if ((in_generic.row(i).array() >= lo.array()).all() && (in_generic.row(i).array() <= hi.array()).all())
      used.push_back(i);
  if (static_cast<Eigen::Index>(used.size()) < options.min_points)
    throw InvalidInput("fit: registered on the landmarks, " + std::to_string(used.size()) + " of the cloud's " +
                       std::to_string(cloud.V.rows()) +
                       " points lie at the head; the landmarks are not on this scan, or in another frame");
  return used;
}

/// A point cloud's head reconstructed: the points cloud_at_head keeps, at the fitted face's
/// resolution unless options.reconstruct gives one.
Mesh reconstruct_head(FitState& state, const Mesh& cloud, const HeadTemplate& t, const FitOptions& options) {
  ReconstructOptions ro = options.reconstruct;
  const std::vector<Eigen::Index> used =
      cloud_at_head(cloud, t, fitted_of(state, t, options), state.registration.transform, options.cloud_crop);
  const Eigen::MatrixXd points = select_rows(cloud.V, used);
  if (ro.target_resolution == 0) {
    // The facial edge sets the trimming's reach; the octree's depth takes cells up to
    // cloud_cell_edges of it.
    ro.target_resolution =
        facial_edge_length(t, facial_of(state, t), options.subdivide.levels) / state.registration.transform.scale;
    ro.cell_factor = options.cloud_cell_edges;
  }
  const Eigen::MatrixXd normals = cloud.has_normals() ? select_rows(cloud.N, used) : Eigen::MatrixXd(0, 3);
  state.report.cloud_points_used = points.rows();
  return reconstruct_surface(points, normals, ro).mesh;
}

/// Throws InvalidInput unless every registration landmark (template frame) is within
/// max_distance of the scan: naming the first that is not, or saying none is.
void check_landmarks_on_scan(const FitState& state, double max_distance) {
  const std::vector<std::string>& used = state.registration_landmarks;
  Eigen::MatrixXd on_face(static_cast<Eigen::Index>(used.size()), 3);
  for (size_t i = 0; i < used.size(); ++i)
    on_face.row(static_cast<Eigen::Index>(i)) = state.key.points.at(used[i]).transpose();
  const ClosestPoints near = state.surface->closest_points(on_face);
  if (near.distances.minCoeff() > max_distance)
    throw InvalidInput("fit: none of the " + std::to_string(used.size()) +
                       " registration landmarks is on the scan (the nearest is " + mm(near.distances.minCoeff()) +
                       " off after registration): place them on the face, in the scan's frame; a scan with "
                       "no surface in front of the face cannot be fitted");
  for (size_t i = 0; i < used.size(); ++i)
    if (near.distances[static_cast<Eigen::Index>(i)] > max_distance)
      throw InvalidInput("fit: landmark '" + used[i] + "' is " + mm(near.distances[static_cast<Eigen::Index>(i)]) +
                         " from the scan surface after registration; place it on the face");
}

/// Every feature point's target from the key points (template frame): the non-key ones
/// derived by the two-point affine maps, or as given when placed by hand.
Eigen::MatrixXd derived_targets(const HeadTemplate& t, const Landmarks& key) {
  Eigen::MatrixXd targets = derive_feature_points(t, key);
  for (const FeaturePoint& p : t.points) {
    if (p.key) continue;
    const auto given = key.points.find(p.name);
    if (given != key.points.end()) targets.row(p.index) = given->second.transpose();
  }
  return targets;
}

/// The RBF's centres (the template's feature points, then its back-of-head points), their
/// displacements to the targets and their lip regions.
struct RoughFitCentres {
  Eigen::MatrixXd centres, displacements;
  Eigen::VectorXi regions;
};

RoughFitCentres rough_fit_centres(const FitState& state, const HeadTemplate& t, const Eigen::VectorXi& vertex_region,
                                  double back_of_head_proportion) {
  RoughFitCentres c;
  c.centres = t.positions();
  c.displacements = state.targets - c.centres;
  c.regions.resize(c.centres.rows());
  for (const FeaturePoint& p : t.points) c.regions[p.index] = vertex_region[p.vertex];
  if (t.back_points.empty()) return c;
  const Eigen::MatrixXd back = back_of_head_points(t, state.targets, back_of_head_proportion);
  const Eigen::Index m = c.centres.rows();
  c.centres.conservativeResize(m + back.rows(), 3);
  c.displacements.conservativeResize(m + back.rows(), 3);
  c.regions.conservativeResize(m + back.rows());
  for (Eigen::Index i = 0; i < back.rows(); ++i) {
    c.centres.row(m + i) = t.back_points[static_cast<size_t>(i)].position.transpose();
    c.displacements.row(m + i) = back.row(i) - c.centres.row(m + i);
    c.regions[m + i] = kElsewhere;
  }
  return c;
}

/// The fine fit's options for the state's scan: never onto its boundary's triangles.
FineFitOptions fine_fit_options(const FitState& state, const FitOptions& options) {
  FineFitOptions ff = options.fine_fit;
  ff.rejected_triangles = state.boundary.triangles;
  return ff;
}

/// The seam exists while some, not all, vertices are on the scan.
bool has_seam(const FitState& state) {
  return state.report.fine_fit_moved > 0 && state.report.fine_fit_moved < state.subdivided.mesh.V.rows();
}

/// One further fine-fit pass: the facial vertices still unmoved carried by the seam's
/// field, then projected; the ones it moves join state.V and state.moved. Returns the
/// number moved (0 when none is left to move).
Eigen::Index carry_and_refit(FitState& state, const FitOptions& options, const FineFitOptions& ff) {
  const Mesh& fitted = state.subdivided.mesh;
  SeamSmoothingOptions carry = options.seam_carry;
  carry.followers = (state.subdivided.labels.array() == 1 && state.moved.array() == 0).cast<int>();
  if (carry.followers.sum() == 0) return 0;
  Mesh carried;
  carried.V = smooth_seam(fitted.F, fitted.V, state.V, state.moved, carry).V;
  carried.F = fitted.F;
  const FineFitResult more = fine_fit(carried, carry.followers, *state.surface, ff);
  state.report.fine_fit_no_hit = more.n_no_hit;
  state.report.fine_fit_too_far = more.n_too_far;
  for (Eigen::Index v = 0; v < state.moved.size(); ++v)
    if (more.moved[v]) {
      state.moved[v] = 1;
      state.V.row(v) = more.V.row(v);
    }
  state.report.fine_fit_moved += more.n_moved;
  return more.n_moved;
}

/// The vertices the repair must not move: the lip contours (mouth open), the lid margins of
/// an eye whose slit is open (every upper margin vertex above its lower partner by at least
/// a quarter of the generic's opening there, so the repair cannot close or invert it; a
/// slit the fit closed or crossed is left to the repair to untangle) and the pinned key
/// points.
Eigen::VectorXi repair_locks(const FitState& state, const HeadTemplate& t) {
  Eigen::VectorXi locked = Eigen::VectorXi::Zero(state.V.rows());
  for (int v : t.lips.contour_upper) locked[v] = 1;
  for (int v : t.lips.contour_lower) locked[v] = 1;
  const auto lock_if_open = [&](const std::vector<int>& upper, const std::vector<int>& lower) {
    if (upper.size() != lower.size()) return;
    for (size_t i = 0; i < upper.size(); ++i) {
      const Eigen::RowVector3d opening = t.mesh.V.row(upper[i]) - t.mesh.V.row(lower[i]);
      if ((state.V.row(upper[i]) - state.V.row(lower[i])).dot(opening) < 0.25 * opening.squaredNorm()) return;
    }
    for (int v : upper) locked[v] = 1;
    for (int v : lower) locked[v] = 1;
  };
  lock_if_open(t.lids.left.margin_upper, t.lids.left.margin_lower);
  lock_if_open(t.lids.right.margin_upper, t.lids.right.margin_lower);
  for (int v : state.pinned_vertices) locked[v] = 1;
  return locked;
}

/// The non-rigid fit of `mesh` (the template's vertices first, as subdivision keeps them)
/// with the feature points on the scan held at their targets, the face outline sliding.
NonrigidFitResult held_nonrigid_fit(const FitState& state, const HeadTemplate& t, const Mesh& mesh,
                                    const Eigen::VectorXi& region, const NonrigidFitOptions& options,
                                    const Eigen::MatrixXd& rest = Eigen::MatrixXd()) {
  const Eigen::Index n = static_cast<Eigen::Index>(state.on_scan.size());
  Eigen::VectorXi vertices(n);
  Eigen::MatrixXd targets(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int index = state.on_scan[static_cast<size_t>(i)];
    vertices[i] = t.points[static_cast<size_t>(index)].vertex;
    targets.row(i) = state.targets.row(index);
  }
  return nonrigid_fit(mesh, region, *state.surface, state.boundary, vertices, targets, options,
                      outline_chain(t, state.on_scan), rest);
}

/// Winds the scan's faces to face away from the template's origin (the centre of the head,
/// between the ear canals), piece by piece: consistently across each piece's edges, and
/// each piece the way most of its area faces. The fit then compares normals with their
/// signs.
void orient_outward(Mesh& scan) {
  const FaceOrientation o = consistent_orientation(scan.F, edge_topology(scan.F, scan.V.rows()));
  std::vector<double> outward(static_cast<std::size_t>(o.n_pieces), 0.0);
  for (Eigen::Index f = 0; f < scan.F.rows(); ++f) {
    const int n = face_size(scan.F, f);
    Eigen::Vector3d area = Eigen::Vector3d::Zero(), centre = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d a = scan.V.row(scan.F(f, k)), b = scan.V.row(scan.F(f, (k + 1) % n));
      area += a.cross(b);
      centre += a / n;
    }
    outward[static_cast<std::size_t>(o.piece[f])] += (o.flip[f] ? -1.0 : 1.0) * area.dot(centre);
  }
  for (Eigen::Index f = 0; f < scan.F.rows(); ++f)
    if ((o.flip[f] != 0) != (outward[static_cast<std::size_t>(o.piece[f])] < 0)) {
      const int n = face_size(scan.F, f);
      scan.F.row(f).head(n).reverseInPlace();
      if (scan.FUV.rows() == scan.F.rows()) scan.FUV.row(f).head(n).reverseInPlace();
    }
}

/// What the repair's passes leave.
struct RepairOutcome {
  Eigen::MatrixXd V;
  Eigen::Index intersections_before = 0, intersections = 0, flipped = 0;
  Eigen::Index faults() const { return intersections + flipped; }
  /// Takes r's shape when it has fewer faults (flipped: r's faces flipped against the
  /// generic); returns whether it did.
  bool take_if_fewer(RepairResult& r, Eigen::Index r_flipped) {
    if (r.intersections_after + r_flipped >= faults()) return false;
    V = std::move(r.V);
    intersections = r.intersections_after;
    flipped = r_flipped;
    return true;
  }
};

/// The repair of state.V: first against the subdivided fit before the refinement, then, if
/// faults remain, against the subdivided generic (the eyelids left alone too), that pass
/// kept only when it leaves fewer faults (pulled towards the generic's layout, a fold on
/// the fitted scan can meet the surface beside it instead). With `release`, faults the
/// locks still hold are repaired with the locks near them released, against each of the
/// two references in turn, each kept only when it leaves fewer faults.
RepairOutcome repair_passes(const FitState& state, const HeadTemplate& t, const RepairOptions& options,
                            const ReleaseOptions* release) {
  const Eigen::MatrixXi& F = state.subdivided.mesh.F;
  const Eigen::MatrixXd& generic = state.generic.mesh.V;
  const Eigen::VectorXi locks = repair_locks(state, t);
  RepairOptions rep = options;
  rep.locked = locks;
  rep.intersections.reset();
  const Eigen::MatrixXd& before_fine =
      state.unrefined.rows() == state.V.rows() ? state.unrefined : state.subdivided.mesh.V;
  RepairResult repaired = repair(state.V, before_fine, F, rep);
  RepairOutcome out;
  out.intersections_before = repaired.intersections_before;
  out.intersections = repaired.intersections_after;
  out.flipped = flipped_faces(repaired.V, generic, F, options.min_cos).size();
  out.V = std::move(repaired.V);
  if (out.faults() == 0) return out;
  rep.intersections = repaired.intersecting_pairs;
  for (Eigen::Index v = 0; v < out.V.rows(); ++v)
    if (state.generic.labels[v] == 1) rep.locked[v] = 1;
  RepairResult again = repair(out.V, generic, F, rep);
  if (out.take_if_fewer(again, again.flipped_after)) rep.intersections = std::move(again.intersecting_pairs);
  if (out.faults() == 0 || release == nullptr || release->rounds == 0) return out;
  RepairOptions held = options;
  held.locked = locks;
  held.intersections = rep.intersections;
  ReleaseOptions order = *release;  // the pinned landmarks give way last
  order.last = Eigen::VectorXi::Zero(out.V.rows());
  for (int v : state.pinned_vertices) order.last[v] = 1;
  // First against the fit before the refinement, then, for what is left (faces turned
  // against the generic's layout but not against that fit), against the generic with the
  // second pass's locks.
  RepairResult freed = repair_releasing_locks(out.V, before_fine, F, held, order);
  if (out.take_if_fewer(freed, flipped_faces(freed.V, generic, F, options.min_cos).size()))
    rep.intersections = std::move(freed.intersecting_pairs);
  if (out.faults() == 0) return out;
  RepairResult towards_generic = repair_releasing_locks(out.V, generic, F, rep, order);
  out.take_if_fewer(towards_generic, towards_generic.flipped_after);
  return out;
}

/// Mean, P95 and max of d, times unit.
void store(const DistanceStats& d, double unit, double& mean, double& p95, double& max) {
  mean = unit * d.mean;
  p95 = unit * d.p95;
  max = unit * d.max;
}

// Wendland's C2 function of t = distance / radius: 1 at 0, 0 from 1 on, smooth between.
double wendland(double t) { return t >= 1.0 ? 0.0 : std::pow(1.0 - t, 4) * (4.0 * t + 1.0); }

// The vertices within `radius` of `seed` along the face sides (Dijkstra over edge lengths of
// V), through vertices with enterable == 1 only, each with its distance, in the order
// settled. `best` (#V, +inf on entry) is scratch space, returned as it came.
std::vector<std::pair<Eigen::Index, double>> within_along_surface(const VertexRings& rings, const Eigen::MatrixXd& V,
                                                                  Eigen::Index seed, double radius,
                                                                  const Eigen::VectorXi& enterable,
                                                                  std::vector<double>& best) {
  std::vector<Eigen::Index> touched{seed};
  best[static_cast<size_t>(seed)] = 0.0;
  using Entry = std::pair<double, Eigen::Index>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  queue.push({0.0, seed});
  std::vector<std::pair<Eigen::Index, double>> reached;
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > best[static_cast<size_t>(v)]) continue;
    reached.emplace_back(v, d);
    for (const Eigen::Index u : rings[static_cast<size_t>(v)]) {
      if (!enterable[u]) continue;
      const double du = d + (V.row(u) - V.row(v)).norm();
      if (!(du < radius)) continue;
      double& bu = best[static_cast<size_t>(u)];
      if (bu <= du) continue;
      if (bu == std::numeric_limits<double>::infinity()) touched.push_back(u);
      bu = du;
      queue.push({du, u});
    }
  }
  for (const Eigen::Index v : touched) best[static_cast<size_t>(v)] = std::numeric_limits<double>::infinity();
  return reached;
}

// The pinned vertices' moves (from `before`) spread over the fitted surface around each,
// within options.spread times the move (at least spread_min_radius) along the surface, by
// compactly supported RBFs (Wendland) that give each pinned vertex its move exactly; the
// neighbours that were on the scan go back onto it (closest point within max_distance),
// so the landmark moves its surroundings along the scan instead of pulling one vertex out
// into a spike the repair then cannot touch (it keeps pinned vertices still).
void spread_pins(FitState& state, const Eigen::MatrixXd& before, const PinOptions& options, double max_distance,
                 const Eigen::MatrixXd& generic, double min_cos) {
  const std::vector<int>& pinned = state.pinned_vertices;
  if (pinned.empty() || !(options.spread > 0)) return;
  const Eigen::Index n = static_cast<Eigen::Index>(pinned.size());
  const Mesh& fitted = state.subdivided.mesh;
  const VertexRings rings = face_side_neighbours(fitted.F, fitted.V.rows());
  Eigen::VectorXi enterable = (state.subdivided.labels.array() == 1).cast<int>();
  for (int v : pinned) enterable[v] = 1;
  Eigen::MatrixXd D(n, 3);
  std::vector<std::vector<std::pair<Eigen::Index, double>>> reach(static_cast<size_t>(n));
  std::vector<double> radius(static_cast<size_t>(n));
  std::vector<double> scratch(static_cast<size_t>(before.rows()), std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = pinned[static_cast<size_t>(i)];
    D.row(i) = state.V.row(v) - before.row(v);
    radius[static_cast<size_t>(i)] = std::max(options.spread * D.row(i).norm(), options.spread_min_radius);
    reach[static_cast<size_t>(i)] =
        within_along_surface(rings, before, v, radius[static_cast<size_t>(i)], enterable, scratch);
  }
  // A(j, i): pin i's function at pin j.
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
  std::map<Eigen::Index, Eigen::Index> pin_index;
  for (Eigen::Index j = 0; j < n; ++j) pin_index[pinned[static_cast<size_t>(j)]] = j;
  for (Eigen::Index i = 0; i < n; ++i)
    for (const auto& [u, d] : reach[static_cast<size_t>(i)]) {
      const auto it = pin_index.find(u);
      if (it != pin_index.end()) A(it->second, i) = wendland(d / radius[static_cast<size_t>(i)]);
    }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  Eigen::MatrixXd C = lu.isInvertible() ? Eigen::MatrixXd(lu.solve(D)) : D;
  if (!C.allFinite() || (A * C - D).norm() > 1e-6 * (1.0 + D.norm())) C = D;
  Eigen::MatrixXd moved_by = Eigen::MatrixXd::Zero(before.rows(), 3);
  Eigen::VectorXi touched = Eigen::VectorXi::Zero(before.rows());
  for (Eigen::Index i = 0; i < n; ++i)
    for (const auto& [u, d] : reach[static_cast<size_t>(i)]) {
      moved_by.row(u) += wendland(d / radius[static_cast<size_t>(i)]) * C.row(i);
      touched[u] = 1;
    }
  std::vector<Eigen::Index> onto_scan;
  for (Eigen::Index u = 0; u < before.rows(); ++u) {
    if (!touched[u] || pin_index.count(u)) continue;
    state.V.row(u) = before.row(u) + moved_by.row(u);
    if (state.moved[u]) onto_scan.push_back(u);
  }
  if (!onto_scan.empty()) {
    const ClosestPoints near = state.surface->closest_points(select_rows(state.V, onto_scan), max_distance);
    for (size_t k = 0; k < onto_scan.size(); ++k) {
      const Eigen::Index row = static_cast<Eigen::Index>(k);
      if (near.triangles[row] >= 0 && near.distances[row] <= max_distance) state.V.row(onto_scan[k]) = near.points.row(row);
    }
  }
  // The spread turns no face over that was not turned before it (against the generic, past
  // the repair's margin min_cos; the repair leaves a shut eye's lids alone, so a lid turned
  // here would stay turned): such a face's spread corners go back where they were, until
  // the spread turns none (a wide spread reaches into a shut lid by a pinned lid point).
  const Eigen::VectorXi was = flipped_faces(before, generic, fitted.F, min_cos);
  std::vector<unsigned char> turned_before(static_cast<size_t>(fitted.F.rows()), 0);
  for (Eigen::Index k = 0; k < was.size(); ++k) turned_before[static_cast<size_t>(was[k])] = 1;
  // Each round puts back at least one vertex and none moves again, so the rounds end.
  for (bool reverted = true; reverted;) {
    reverted = false;
    const Eigen::VectorXi turned = flipped_faces(state.V, generic, fitted.F, min_cos);
    for (Eigen::Index k = 0; k < turned.size(); ++k) {
      const int f = turned[k];
      if (turned_before[static_cast<size_t>(f)]) continue;
      for (int c = 0; c < face_size(fitted.F, f); ++c) {
        const int v = fitted.F(f, c);
        if (!touched[v] || pin_index.count(v) || state.V.row(v) == before.row(v)) continue;
        state.V.row(v) = before.row(v);
        reverted = true;
      }
    }
  }
}

}  // namespace

void check_fit_options(const FitOptions& o) {
  if (o.subdivide.levels < 0 || o.subdivide.levels > 3) throw InvalidInput("fit: subdivision levels must be 0 to 3");
  if (!(o.fine_fit.max_distance > 0)) throw InvalidInput("fit: the fine-fit distance threshold must be positive");
  if (o.fine_fit_passes < 1) throw InvalidInput("fit: the fine fit needs at least one pass");
  if (o.rigid_blend_rings < 1) throw InvalidInput("fit: rigid_blend_rings must be at least 1");
  if (!(o.nonrigid_rest_rough >= 0 && o.nonrigid_rest_rough <= 1))
    throw InvalidInput("fit: nonrigid_rest_rough must be in [0, 1]");
  if (!(o.cloud_cell_edges > 0) || !std::isfinite(o.cloud_cell_edges))
    throw InvalidInput("fit: cloud_cell_edges must be positive and finite");
  const RegistrationChecks& c = o.registration_checks;
  if (!(c.max_rms_fraction > 0) || !(c.units_factor >= 1) || !(c.head_size_factor >= 1) ||
      !(c.max_landmark_distance > 0))
    throw InvalidInput(
        "fit: registration_checks: max_rms_fraction and max_landmark_distance must be positive, units_factor and "
        "head_size_factor at least 1");
  if (!(o.cloud_crop.margin >= 0) || o.cloud_crop.min_points < 100)
    throw InvalidInput("fit: cloud_crop: margin must be 0 or more and min_points at least 100");
  if (o.decimate_above > 0 && o.decimate_to < 100)
    throw InvalidInput("fit: decimate_to must be at least 100 triangles when decimate_above is set");
  if (!(o.pin.max_distance >= 0) || !(o.pin.on_border_distance >= 0))
    throw InvalidInput("fit: pin: max_distance and on_border_distance must be 0 or more");
  if (!(o.pin.spread >= 0) || !(o.pin.spread_min_radius >= 0) || !(o.pin.min_separation >= 0))
    throw InvalidInput("fit: pin: spread, spread_min_radius and min_separation must be 0 or more");
  if (o.repair_release.rounds < 0 || o.repair_release.rings < 1 || o.repair_release.blend_steps < 0 ||
      o.repair_release.pin_rings < 0)
    throw InvalidInput("fit: repair_release: rounds, blend_steps and pin_rings must be 0 or more, rings at least 1");
  if (!(o.unfollowed_distance > 0))
    throw InvalidInput("fit: unfollowed_distance must be positive, got " + std::to_string(o.unfollowed_distance));
  if (!(o.repair.min_cos >= -1.0 && o.repair.min_cos < 1.0))
    throw InvalidInput("fit: repair.min_cos must be in [-1, 1), got " + std::to_string(o.repair.min_cos));
}

SubdivisionResult subdivide_generic(const HeadTemplate& t, const SubdivideOptions& options) {
  constexpr const char* kEyelids[] = {"eyelids"};
  return subdivide(t.mesh, options, {}, group_mask(t, kEyelids));
}

void register_landmarks(FitState& state, const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t,
                        const FitOptions& options) {
  validate_mesh(scan, "scan");
  state.given = landmarks;
  state.completed = complete_key_points(landmarks, t);
  state.report.estimated_key_points = state.completed.estimated;
  std::vector<std::string>& used = state.registration_landmarks;
  used.clear();
  for (const std::string& name : t.registration_landmarks)
    if (state.completed.points.count(name)) used.push_back(name);
  if (used.size() < 3)
    throw InvalidInput("fit: the landmarks hold " + std::to_string(used.size()) +
                       " of the template's registration landmarks; at least 3 are needed (eye corners, nose, mouth)");
  Eigen::MatrixXd src(static_cast<Eigen::Index>(used.size()), 3), dst(src.rows(), 3);
  for (size_t i = 0; i < used.size(); ++i) {
    src.row(static_cast<Eigen::Index>(i)) = state.completed.points.at(used[i]).transpose();
    dst.row(static_cast<Eigen::Index>(i)) = t.points[static_cast<size_t>(t.index_of(used[i]))].position.transpose();
  }
  const RegisterResult& reg = state.registration = register_similarity(src, dst, options.registration);
  state.report.scan_to_generic = reg.transform;
  state.report.registration_rms = reg.rms_residual;
  const RegistrationChecks& checks = options.registration_checks;
  const double face_size = (dst.colwise().maxCoeff() - dst.colwise().minCoeff()).norm();
  if (reg.rms_residual > checks.max_rms_fraction * face_size)
    throw InvalidInput("fit: the registration landmarks do not match the template's layout (RMS " +
                       mm(reg.rms_residual) + " after registration): check the landmark order and names");
  check_stated_units(landmarks, t, reg.transform.scale, checks.units_factor);
  check_head_size(scan, t, reg.transform.scale, checks.head_size_factor);
}

void prepare_surface(FitState& state, const Mesh& scan, const HeadTemplate& t, const FitOptions& options) {
  require(!state.registration_landmarks.empty(), "prepare_surface", "the registration");
  state.report.scan_was_point_cloud = scan.is_point_cloud();
  if (scan.is_point_cloud()) {
    state.scan = reconstruct_head(state, scan, t, options);
  } else {
    FillHolesResult filled = fill_holes(scan, options.fill_holes);
    state.report.holes_filled = static_cast<Eigen::Index>(filled.filled.size());
    state.scan = std::move(filled.mesh);
    // The fit reads positions and faces only: the scan's normals, colours and UVs go.
    state.scan.N.resize(0, 3);
    state.scan.C.resize(0, 3);
    state.scan.UV.resize(0, 2);
    state.scan.FUV.resize(0, state.scan.F.cols());
    if (options.decimate_above > 0 && triangle_count(state.scan.F) > options.decimate_above) {
      DecimateResult reduced = decimate(state.scan, options.decimate_to);
      state.report.scan_decimated_from = reduced.triangles_before;
      state.report.decimation_cell = reduced.cell;
      state.scan = std::move(reduced.mesh);  // the full-resolution copy is freed here
    }
  }
  state.report.scan_vertices = state.scan.V.rows();
  state.report.scan_faces = state.scan.F.rows();
}

void place_scan(FitState& state) {
  require(state.scan.F.rows() > 0, "place_scan", "the prepared scan surface");
  const Similarity& to_generic = state.registration.transform;
  state.scan.V = to_generic.apply(state.scan.V);
  if (state.scan.has_normals()) state.scan.N = (state.scan.N * to_generic.rotation.transpose()).eval();
  orient_outward(state.scan);
  state.key = Landmarks{};
  for (const auto& [name, p] : state.completed.points)
    state.key.points[name] = to_generic.apply(p.transpose()).transpose();
  // Few queries are asked of the scan (tens of thousands, against 200k triangles): the
  // faster build saves more than the queries lose.
  state.surface = std::make_shared<const ScanSurface>(state.scan.V, state.scan.F, SurfaceBuild::few_queries);
  state.boundary = find_scan_boundary(*state.surface);
}

void place_feature_points(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.surface != nullptr, "place_feature_points", "the scan surface");
  // The registration landmarks (eyes, nose, mouth) must lie on the scan; other key points
  // (ears, jaw) may lie where a front-only scan has nothing.
  check_landmarks_on_scan(state, options.registration_checks.max_landmark_distance);
  state.targets = derived_targets(t, state.key);
  // Only the facial non-key points are back-projected along the front view: an ear, the
  // scalp behind it or the neck is not what the front view sees at its place (the ray's
  // first hit is the cheek or jaw in front of it, up to 2 cm away), and pulling an ear
  // point there folds the ear into the scalp.
  // A point the user placed is on the scan already and stays as given.
  std::vector<int> seen;
  for (const FeaturePoint& p : t.points)
    if (!p.key && is_facial(p.region) && !state.given.points.count(p.name)) seen.push_back(p.index);
  const Backprojection bp = backproject(select_rows(state.targets, seen), *state.surface, options.backproject);
  // Feature points whose target is on the scan (the given points, back-projected hits)
  // hold the non-rigid fit.
  state.on_scan.clear();
  for (const FeaturePoint& p : t.points)
    if (state.given.points.count(p.name) && state.key.points.count(p.name)) state.on_scan.push_back(p.index);
  state.report.feature_points_on_scan = 0;
  for (size_t i = 0; i < seen.size(); ++i) {
    if (!bp.hit[static_cast<Eigen::Index>(i)]) continue;
    state.targets.row(seen[i]) = bp.points.row(static_cast<Eigen::Index>(i));
    state.on_scan.push_back(seen[i]);
    ++state.report.feature_points_on_scan;
  }
}

void fit_rough(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.targets.rows() == static_cast<Eigen::Index>(t.points.size()), "fit_rough",
          "the feature points' targets");
  const Eigen::VectorXi vertex_region = lip_regions(t, state.targets);
  const RoughFitCentres c = rough_fit_centres(state, t, vertex_region, options.back_of_head_proportion);
  state.rough = t.mesh;
  state.rough.V = deform_by_regions(t.mesh.V, vertex_region, c.centres, c.displacements, c.regions);
  state.rough.N.resize(0, 3);
}

void fit_nonrigid(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.rough.V.rows() == t.mesh.V.rows(), "fit_nonrigid", "the rough fit");
  const Eigen::VectorXi& fitted = fitted_of(state, t, options);
  if (!options.nonrigid) return;
  require(state.surface != nullptr, "fit_nonrigid", "the scan surface");
  // The stiffness term keeps the edges of a shape between the generic and the rough fit:
  // the rough fit's own shape carries its folds (a jaw opened by the feature points alone
  // folds under the chin and along the jaw line) into the fit, the generic's loses the
  // identity the feature points gave where the scan is far.
  const Eigen::MatrixXd rest = t.mesh.V + options.nonrigid_rest_rough * (state.rough.V - t.mesh.V);
  const NonrigidFitResult nr = held_nonrigid_fit(state, t, state.rough, fitted, options.nonrigid_fit, rest);
  state.rough.V = nr.V;
  state.report.nonrigid_matched = nr.n_matched;
  state.report.nonrigid_rejected_boundary = nr.n_rejected_boundary;
  state.report.nonrigid_rejected_normal = nr.n_rejected_normal;
  state.report.nonrigid_rejected_far = nr.n_rejected_far;
}

void refine_nonrigid(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  if (!options.refine || !options.nonrigid) return;
  require(state.surface != nullptr, "refine_nonrigid", "the scan surface");
  require(state.subdivided.labels.size() > 0, "refine_nonrigid", "the subdivided fit");
  state.unrefined = state.subdivided.mesh.V;
  state.subdivided.mesh.V =
      held_nonrigid_fit(state, t, state.subdivided.mesh, state.subdivided.labels, options.nonrigid_refine).V;
}

void subdivide_fit(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.rough.V.rows() == t.mesh.V.rows(), "subdivide_fit", "the rough fit");
  // The coarse groups follow the first non-rigid fit only.
  const Eigen::VectorXi labels =
      fitted_of(state, t, options).cwiseMin(Eigen::VectorXi::Ones(t.mesh.V.rows()) - group_mask(t, options.coarse_groups));
  state.subdivided = subdivide(state.rough, options.subdivide, {}, labels);
  state.unrefined.resize(0, 3);
}

void fit_fine(FitState& state, const FitOptions& options) {
  require(state.surface != nullptr, "fit_fine", "the scan surface");
  require(state.subdivided.labels.size() > 0, "fit_fine", "the subdivided fit");
  const FineFitResult fine = fine_fit(state.subdivided.mesh, state.subdivided.labels, *state.surface,
                                      fine_fit_options(state, options));
  state.V = fine.V;  // moved vertices on the scan, the rest as before the fine fit
  state.moved = fine.moved;
  state.pinned_vertices.clear();
  state.report.fine_fit_moved = fine.n_moved;
  state.report.fine_fit_no_hit = fine.n_no_hit;
  state.report.fine_fit_too_far = fine.n_too_far;
}

void pin_key_points(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  if (!options.pin_key_points) return;
  require(state.moved.size() == state.subdivided.mesh.V.rows() && state.moved.size() > 0, "pin_key_points",
          "the fine fit");
  // The landmarks the user gave are correspondences: their vertices go to the landmark's
  // closest point on the scan (so placement noise off the surface is not kept); the face
  // outline's points to the closest scan point of their place on the outline's polyline.
  const std::vector<int>& given = state.on_scan;  // the given points first, in order
  std::vector<unsigned char> left_out(given.size(), 0);  // the outline, when not pinned
  if (!options.pin.outline)
    for (int k : outline_chain(t, given)) left_out[static_cast<size_t>(k)] = 1;
  std::vector<int> pinned;
  for (size_t i = 0; i < given.size(); ++i)
    if (!left_out[i] && state.given.points.count(t.points[static_cast<size_t>(given[i])].name))
      pinned.push_back(given[i]);
  Eigen::VectorXi vertices(static_cast<Eigen::Index>(pinned.size()));
  for (size_t i = 0; i < pinned.size(); ++i)
    vertices[static_cast<Eigen::Index>(i)] = t.points[static_cast<size_t>(pinned[i])].vertex;
  const Eigen::MatrixXd targets =
      sliding_targets(state.V, vertices, select_rows(state.targets, pinned), outline_chain(t, pinned));
  const PinOptions& pin = options.pin;
  const Eigen::MatrixXd before = state.V;
  const ClosestPoints near = state.surface->closest_points(targets, pin.max_distance);
  std::map<std::string, Eigen::RowVector3d> to;  // the pinned points' positions, by name
  for (size_t i = 0; i < pinned.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (near.triangles[k] < 0 || !(near.distances[k] <= pin.max_distance)) continue;
    if (near.distances[k] > pin.on_border_distance &&
        on_scan_boundary(*state.surface, state.boundary, near.triangles[k], near.barycentric.row(k).transpose()))
      continue;  // a landmark over a hole: its closest point is the hole's rim
    to[t.points[static_cast<size_t>(pinned[i])].name] = near.points.row(k);
  }
  // The pairs that meet on a shut eye or a closed mouth are kept min_separation apart in
  // the generic's order (upper lid above lower): placement noise can put the upper point
  // below the lower one, and pinned so, the lids or lips would cross where the repair
  // cannot undo it (it keeps pinned vertices still).
  for (const auto& [a, b] : meeting_pairs(t)) {
    if (!(a < b) || !to.count(a) || !to.count(b)) continue;
    const Eigen::RowVector3d apart = t.mesh.V.row(t.points[static_cast<size_t>(t.index_of(a))].vertex) -
                                     t.mesh.V.row(t.points[static_cast<size_t>(t.index_of(b))].vertex);
    if (!(apart.norm() > 0)) continue;
    const Eigen::RowVector3d u = apart.normalized();
    const double gap = (to[a] - to[b]).dot(u);
    if (gap >= pin.min_separation) continue;
    to[a] += 0.5 * (pin.min_separation - gap) * u;
    to[b] -= 0.5 * (pin.min_separation - gap) * u;
  }
  for (size_t i = 0; i < pinned.size(); ++i) {
    const auto it = to.find(t.points[static_cast<size_t>(pinned[i])].name);
    if (it == to.end()) continue;
    const int v = vertices[static_cast<Eigen::Index>(i)];
    state.V.row(v) = it->second;
    state.pinned_vertices.push_back(v);
    if (!state.moved[v]) {
      state.moved[v] = 1;
      ++state.report.fine_fit_moved;
    }
    ++state.report.key_points_pinned;
  }
  if (state.generic.mesh.V.rows() == 0) state.generic = subdivide_generic(t, options.subdivide);
  spread_pins(state, before, pin, options.fine_fit.max_distance, state.generic.mesh.V, options.repair.min_cos);
}

void smooth_fit_seam(FitState& state, const FitOptions& options) {
  require(state.moved.size() == state.subdivided.mesh.V.rows() && state.moved.size() > 0, "smooth_fit_seam",
          "the fine fit");
  const FineFitOptions ff = fine_fit_options(state, options);
  for (int pass = 1; pass < options.fine_fit_passes && has_seam(state); ++pass)
    if (carry_and_refit(state, options, ff) == 0) break;
  const Mesh& fitted = state.subdivided.mesh;
  if (has_seam(state)) state.V = smooth_seam(fitted.F, fitted.V, state.V, state.moved, options.seam_smoothing).V;
}

void carry_rigid_groups(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.V.rows() == state.subdivided.mesh.V.rows() && state.V.rows() > 0, "carry_rigid_groups",
          "the fine fit");
  const Eigen::VectorXi in_template = group_mask(t, options.rigid_groups);
  if (in_template.sum() == 0) return;
  if (state.generic.mesh.V.rows() == 0) state.generic = subdivide_generic(t, options.subdivide);
  const Mesh& fitted = state.subdivided.mesh;
  const Eigen::VectorXi in_group = subdivide(t.mesh, options.subdivide, {}, in_template).labels;
  const VertexRings neighbours = face_side_neighbours(fitted.F, fitted.V.rows());
  const int blend = options.rigid_blend_rings;
  // Rings from the border (group vertices with a neighbour outside the group) into the
  // group, as far as the blend reaches; farther vertices take the carried shape whole.
  std::vector<Eigen::Index> border;
  for (Eigen::Index v = 0; v < in_group.size(); ++v)
    if (in_group[v] && std::any_of(neighbours[static_cast<size_t>(v)].begin(), neighbours[static_cast<size_t>(v)].end(),
                                   [&](Eigen::Index w) { return !in_group[w]; }))
      border.push_back(v);
  Eigen::VectorXd weight = in_group.cast<double>();
  const std::vector<std::vector<Eigen::Index>> rings = grow_rings(neighbours, border, blend - 1, in_group);
  for (size_t r = 0; r < rings.size(); ++r)
    for (Eigen::Index v : rings[r]) weight[v] = static_cast<double>(r) / blend;
  // Connected parts of the group, each carried by its own similarity.
  Eigen::VectorXi seen = Eigen::VectorXi::Zero(in_group.size());
  for (Eigen::Index seed = 0; seed < in_group.size(); ++seed) {
    if (!in_group[seed] || seen[seed]) continue;
    std::vector<Eigen::Index> members;
    for (const auto& ring : grow_rings(neighbours, {seed}, static_cast<int>(in_group.size()), in_group))
      members.insert(members.end(), ring.begin(), ring.end());
    for (Eigen::Index v : members) seen[v] = 1;
    if (members.size() < 4) continue;
    const Eigen::Matrix3Xd from = select_rows(state.generic.mesh.V, members).transpose();
    const Eigen::Matrix4d similarity = Eigen::umeyama(from, select_rows(state.V, members).transpose(), true);
    const Eigen::Matrix3Xd carried = (similarity.topLeftCorner<3, 3>() * from).colwise() + similarity.topRightCorner<3, 1>();
    for (size_t i = 0; i < members.size(); ++i) {
      const Eigen::Index v = members[i];
      state.V.row(v) += weight[v] * (carried.col(static_cast<Eigen::Index>(i)).transpose() - state.V.row(v));
      // The repair's first reference (the fit before the refinement, or before the fine fit
      // when nothing was refined) holds the carried part too, or the repair would pull it
      // back towards the fold.
      state.subdivided.mesh.V.row(v) = state.V.row(v);
      if (state.unrefined.rows() == state.V.rows()) state.unrefined.row(v) = state.V.row(v);
    }
  }
}

void repair_fit(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.V.rows() == state.subdivided.mesh.V.rows() && state.V.rows() > 0, "repair_fit", "the fine fit");
  if (state.generic.mesh.V.rows() == 0) state.generic = subdivide_generic(t, options.subdivide);
  FitReport& report = state.report;
  report.flipped_before_repair = flipped_faces(state.V, state.generic.mesh.V, state.subdivided.mesh.F).size();
  RepairOutcome best = repair_passes(state, t, options.repair, &options.repair_release);
  report.intersections_before_repair = best.intersections_before;
  // A region free to grow further smooths more of the fitted surface: worth it only when
  // it leaves the head clean, and only for faces turned over (not those within the margin
  // of edge-on, repair.min_cos, that the passes could not turn back).
  const Eigen::MatrixXi& F = state.subdivided.mesh.F;
  const auto turned_over = [&](const Eigen::MatrixXd& V) {
    return static_cast<Eigen::Index>(flipped_faces(V, state.generic.mesh.V, F).size());
  };
  // Each further attempt runs only while faults remain, and is kept only if it leaves none:
  // first from a wider neighbourhood of each fault (with the release), then free to grow.
  const auto clean_or_keep = [&](const RepairOptions& wider, const ReleaseOptions* release) {
    if (best.intersections + turned_over(best.V) == 0) return;
    RepairOutcome clean = repair_passes(state, t, wider, release);
    if (clean.faults() == 0) best = std::move(clean);
  };
  if (options.repair_retry_rings > options.repair.rings) {
    RepairOptions wider = options.repair;
    wider.rings = options.repair_retry_rings;
    clean_or_keep(wider, &options.repair_release);
  }
  if (options.repair_fallback_rings > options.repair.max_extra_rings) {
    RepairOptions wider = options.repair;
    wider.max_extra_rings = options.repair_fallback_rings;
    clean_or_keep(wider, nullptr);
  }
  state.V = std::move(best.V);
  report.intersections = best.intersections;
  report.flipped = turned_over(state.V);
}

void measure_fit(FitState& state, const HeadTemplate& t, const FitOptions& options) {
  require(state.V.rows() == state.subdivided.mesh.V.rows() && state.V.rows() > 0, "measure_fit", "the fitted mesh");
  require(state.generic.mesh.V.rows() > 0, "measure_fit", "the subdivided generic");
  FitReport& report = state.report;
  const Similarity to_output = options.output_in_scan_frame ? state.registration.transform.inverse() : Similarity{};
  const double unit = to_output.scale;
  const ScanSurface result_surface(state.V, state.subdivided.mesh.F);
  const Eigen::VectorXd scan_distances = point_distances(state.scan.V, result_surface);
  store(distance_stats(scan_distances), unit, report.scan_to_result_mean, report.scan_to_result_p95,
        report.scan_to_result_max);
  report.scan_points_measured = scan_distances.size();
  report.scan_unfollowed = (scan_distances.array() > options.unfollowed_distance).count();
  report.unfollowed_distance = options.unfollowed_distance * unit;
  std::vector<Eigen::Index> fitted_ids;
  for (Eigen::Index v = 0; v < state.moved.size(); ++v)
    if (state.moved[v]) fitted_ids.push_back(v);
  if (!fitted_ids.empty())
    store(distance_stats(point_distances(select_rows(state.V, fitted_ids), *state.surface)), unit,
          report.result_to_scan_mean, report.result_to_scan_p95, report.result_to_scan_max);
  state.output = state.subdivided.mesh;
  state.output.V = to_output.apply(state.V);
  report.landmark_residuals.clear();
  for (const auto& [name, p] : state.given.points) {
    if (!t.has_point(name)) continue;
    const int v = t.points[static_cast<size_t>(t.index_of(name))].vertex;
    Eigen::Vector3d given = p;
    if (!options.output_in_scan_frame) given = state.registration.transform.apply(p.transpose()).transpose();
    report.landmark_residuals.emplace_back(name, (state.output.V.row(v).transpose() - given).norm());
  }
  const Mesh& generic = state.generic.mesh;
  report.topology_identical = generic.F.rows() == state.output.F.rows() && generic.F.cols() == state.output.F.cols() &&
                              generic.F == state.output.F && generic.V.rows() == state.output.V.rows();
  report.result_vertices = state.output.V.rows();
  report.result_faces = state.output.F.rows();
}

}  // namespace head_recon
