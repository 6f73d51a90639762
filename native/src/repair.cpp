#include "head_recon/repair.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/laplacian.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/self_intersections.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

using Vec3 = Eigen::Vector3d;

void validate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& what) {
  Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  validate_mesh(mesh, what);
}

void validate_pair(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                   const Eigen::MatrixXi& F, const std::string& what) {
  validate(V, F, what);
  if (V_reference.rows() != V.rows() || V_reference.cols() != 3) {
    std::ostringstream msg;
    msg << what << ": V_reference must be " << V.rows() << " by 3 like V, got "
        << V_reference.rows() << " by " << V_reference.cols();
    throw InvalidInput(msg.str());
  }
  validate(V_reference, F, what + " (V_reference)");
}

// Sum of the cross products of a face's triangles: twice its area along its normal.
Vec3 face_area_vector(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::Index f) {
  const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  if (face_size(F, f) == 3) return (b - a).cross(c - a);
  const Vec3 d = V.row(F(f, 3));
  return (c - a).cross(d - b);
}

Eigen::VectorXi ids_of(const std::vector<char>& flags) {
  Eigen::Index count = std::count(flags.begin(), flags.end(), char{1});
  Eigen::VectorXi ids(count);
  Eigen::Index k = 0;
  for (std::size_t f = 0; f < flags.size(); ++f)
    if (flags[f]) ids[k++] = static_cast<int>(f);
  return ids;
}

bool face_flipped(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                  const Eigen::MatrixXi& F, Eigen::Index f, double min_cos) {
  const Vec3 n = face_area_vector(V, F, f), r = face_area_vector(V_reference, F, f);
  const double length = n.norm() * r.norm();
  return length > 0 && n.dot(r) < min_cos * length;
}

// A face's area; `thin` tells whether a corner angle is below min_angle.
double face_area_and_angle(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::Index f,
                           double min_angle, bool& thin) {
  thin = false;
  const int n = face_size(F, f);
  for (int k = 0; k < n; ++k) {
    const Vec3 p = V.row(F(f, k));
    const Vec3 e1 = Vec3(V.row(F(f, (k + 1) % n))) - p;
    const Vec3 e2 = Vec3(V.row(F(f, (k + n - 1) % n))) - p;
    const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    if (!(angle >= min_angle)) thin = true;
  }
  return 0.5 * face_area_vector(V, F, f).norm();
}

bool too_small(double area, double threshold) { return !(area >= threshold) || area == 0; }

Eigen::VectorXi find_flipped(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                             const Eigen::MatrixXi& F, double min_cos) {
  std::vector<char> flipped(static_cast<std::size_t>(F.rows()), 0);
  parallel_for(F.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t f = begin; f < end; ++f)
      flipped[f] = face_flipped(V, V_reference, F, f, min_cos);
  });
  return ids_of(flipped);
}

Eigen::VectorXi find_degenerate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                double min_area_ratio, double min_angle) {
  const Eigen::Index n_faces = F.rows();
  if (n_faces == 0) return Eigen::VectorXi(0);
  Eigen::VectorXd area(n_faces);
  std::vector<char> degenerate(static_cast<std::size_t>(n_faces), 0);
  parallel_for(n_faces, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t f = begin; f < end; ++f) {
      bool thin = false;
      area[f] = face_area_and_angle(V, F, f, min_angle, thin);
      degenerate[f] = thin;
    }
  });
  const double threshold = min_area_ratio * area.mean();
  for (Eigen::Index f = 0; f < n_faces; ++f)
    if (too_small(area[f], threshold)) degenerate[f] = 1;
  return ids_of(degenerate);
}

// ----- repair ------------------------------------------------------------------------------

constexpr double kMinAreaRatio = 1e-6;
constexpr double kMinAngle = 1e-4;

// The defects of a shape being repaired, kept face by face so that a round re-examines only
// the faces whose corners moved.
class DefectTracker {
 public:
  DefectTracker(const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F,
                const FaceTriangulation& mesh, const Eigen::VectorXi& locked, double min_cos)
      : reference_(V_reference),
        min_cos_(min_cos),
        F_(F),
        mesh_(mesh),
        free_(static_cast<std::size_t>(F.rows()), 1),
        flipped_(static_cast<std::size_t>(F.rows()), 0),
        thin_(static_cast<std::size_t>(F.rows()), 0),
        area_(F.rows()) {
    if (locked.size() == 0) return;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      bool free = false;
      for (int k = 0; k < face_size(F, f) && !free; ++k) free = locked[F(f, k)] == 0;
      free_[static_cast<std::size_t>(f)] = free;
    }
  }

  // Examines every face of V; `known`, when given, are V's self-intersecting pairs.
  void detect_all(const Eigen::MatrixXd& V, const std::vector<std::pair<int, int>>* known) {
    pairs_ = known ? *known : self_intersecting_pairs(V, mesh_, nullptr);
    parallel_for(F_.rows(), [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
      for (std::ptrdiff_t f = begin; f < end; ++f) examine(V, static_cast<int>(f));
    });
  }

  // Re-examines the faces `changed` (ascending, unique) of V; the others are as before.
  void update(const Eigen::MatrixXd& V, const std::vector<int>& changed) {
    std::vector<char> is_changed(static_cast<std::size_t>(F_.rows()), 0);
    std::vector<int> triangles;
    for (int f : changed) {
      is_changed[f] = 1;
      for (int t = mesh_.first[f]; t < mesh_.first[f + 1]; ++t) triangles.push_back(t);
    }
    parallel_for(static_cast<std::ptrdiff_t>(changed.size()),
                 [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                   for (std::ptrdiff_t i = begin; i < end; ++i) examine(V, changed[i]);
                 });
    std::vector<std::pair<int, int>> pairs = self_intersecting_pairs(V, mesh_, &triangles);
    for (const auto& pair : pairs_)
      if (!is_changed[pair.first] && !is_changed[pair.second]) pairs.push_back(pair);
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    pairs_.swap(pairs);
  }

  Eigen::Index intersections() const { return static_cast<Eigen::Index>(pairs_.size()); }
  const std::vector<std::pair<int, int>>& pairs() const { return pairs_; }
  Eigen::Index flipped() const {
    return static_cast<Eigen::Index>(std::count(flipped_.begin(), flipped_.end(), char{1}));
  }
  Eigen::Index degenerate() const {
    const std::vector<char> flags = degenerate_flags();
    return static_cast<Eigen::Index>(std::count(flags.begin(), flags.end(), char{1}));
  }

  // The faces to untangle, ascending: defects of V that the reference does not share and
  // that moving a free vertex can reach (a face, or for a pair either face, has a corner
  // that is not locked).
  std::vector<int> offending() {
    std::vector<char> bad = flipped_;
    for (const auto& pair : pairs_)
      if ((free_[pair.first] || free_[pair.second]) &&
          !faces_intersect(reference_, mesh_, pair.first, pair.second)) {
        bad[pair.first] = 1;
        bad[pair.second] = 1;
      }
    const std::vector<char> degenerate = degenerate_flags();
    if (std::find(degenerate.begin(), degenerate.end(), char{1}) != degenerate.end()) {
      if (!reference_degenerate_found_) {
        const Eigen::VectorXi ids = find_degenerate(reference_, F_, kMinAreaRatio, kMinAngle);
        reference_degenerate_.assign(static_cast<std::size_t>(F_.rows()), 0);
        for (Eigen::Index k = 0; k < ids.size(); ++k) reference_degenerate_[ids[k]] = 1;
        reference_degenerate_found_ = true;
      }
      for (std::size_t f = 0; f < degenerate.size(); ++f)
        if (degenerate[f] && !reference_degenerate_[f]) bad[f] = 1;
    }
    // A face with only locked corners still offends as part of a pair whose other face can
    // move; it seeds the region around it, so the free neighbours make room.
    std::vector<char> reachable = free_;
    for (const auto& pair : pairs_) {
      if (bad[pair.second] && free_[pair.second]) reachable[pair.first] = 1;
      if (bad[pair.first] && free_[pair.first]) reachable[pair.second] = 1;
    }
    std::vector<int> faces;
    for (std::size_t f = 0; f < bad.size(); ++f)
      if (bad[f] && reachable[f]) faces.push_back(static_cast<int>(f));
    return faces;
  }

 private:
  void examine(const Eigen::MatrixXd& V, int f) {
    bool thin = false;
    area_[f] = face_area_and_angle(V, F_, f, kMinAngle, thin);
    thin_[f] = thin;
    flipped_[f] = face_flipped(V, reference_, F_, f, min_cos_);
  }

  std::vector<char> degenerate_flags() const {
    std::vector<char> flags = thin_;
    if (area_.size() == 0) return flags;
    const double threshold = kMinAreaRatio * area_.mean();
    for (Eigen::Index f = 0; f < area_.size(); ++f)
      if (too_small(area_[f], threshold)) flags[static_cast<std::size_t>(f)] = 1;
    return flags;
  }

  const Eigen::MatrixXd& reference_;
  double min_cos_;
  const Eigen::MatrixXi& F_;
  const FaceTriangulation& mesh_;
  std::vector<char> free_;  // per face: a corner is not locked
  std::vector<std::pair<int, int>> pairs_;
  std::vector<char> flipped_, thin_;
  Eigen::VectorXd area_;
  std::vector<char> reference_degenerate_;
  bool reference_degenerate_found_ = false;
};

// Adds to `region` the free vertices within `rings` edges of `seeds` (seeds included).
// Locked vertices are passed through but never added.
void add_rings(const std::vector<Eigen::Index>& seeds, int rings, const VertexRings& neighbours,
               const Eigen::VectorXi& locked, std::vector<char>& region) {
  for (const auto& ring : grow_rings(neighbours, seeds, rings))
    for (const Eigen::Index v : ring)
      if (!(locked.size() > 0 && locked[v] == 1)) region[static_cast<std::size_t>(v)] = 1;
}

// Smooth displacement of the region: minimises the squared uniform Laplacian of D at every
// vertex whose Laplacian involves a region vertex, the vertices outside the region fixed at
// D. The fixed vertices give boundary values and slopes, so a displacement the fixed
// vertices carry (a fitted lip contour that may not move) continues smoothly into the
// region instead of ending in a spike. A tiny pull towards zero displacement (the
// reference) keeps the system definite for a region without fixed neighbours. Returns the
// members' rows (members: the region's vertices, ascending).
Eigen::MatrixXd smooth_displacement(const std::vector<Eigen::Index>& members,
                                    const std::vector<char>& region, const VertexRings& neighbours,
                                    const Eigen::SparseMatrix<double>& laplacian,
                                    const Eigen::MatrixXd& D) {
  // The energy's rows: the members, then their neighbours in the order first met.
  std::vector<int> row(region.size(), -1);
  std::vector<Eigen::Index> rows;
  auto add_row = [&](Eigen::Index v) {
    if (row[static_cast<std::size_t>(v)] < 0) {
      row[static_cast<std::size_t>(v)] = static_cast<int>(rows.size());
      rows.push_back(v);
    }
  };
  for (const Eigen::Index v : members) {
    add_row(v);
    for (const Eigen::Index u : neighbours[static_cast<std::size_t>(v)]) add_row(u);
  }
  std::vector<Eigen::Triplet<double>> entries;
  for (std::size_t r = 0; r < rows.size(); ++r)  // row w of the symmetric Laplacian
    for (Eigen::SparseMatrix<double>::InnerIterator it(laplacian, rows[r]); it; ++it)
      entries.emplace_back(static_cast<Eigen::Index>(r), it.row(), it.value());
  Eigen::SparseMatrix<double> M(static_cast<Eigen::Index>(rows.size()), laplacian.cols());
  M.setFromTriplets(entries.begin(), entries.end());
  Eigen::VectorXi fixed(static_cast<Eigen::Index>(region.size()));
  for (std::size_t v = 0; v < region.size(); ++v) fixed(static_cast<Eigen::Index>(v)) = !region[v];
  return FixedSolve::least_squares(M, {}, fixed, 1e-6, "repair: the region's bi-Laplacian")
      .solve(D);
}

}  // namespace

Eigen::VectorXi flipped_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                              const Eigen::MatrixXi& F, double min_cos) {
  validate_pair(V, V_reference, F, "flipped_faces");
  if (!(min_cos >= -1.0 && min_cos <= 1.0))
    throw InvalidInput("flipped_faces: min_cos must be in [-1, 1], got " + std::to_string(min_cos));
  return find_flipped(V, V_reference, F, min_cos);
}

Eigen::VectorXi degenerate_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 double min_area_ratio, double min_angle) {
  validate(V, F, "degenerate_faces");
  if (!(min_area_ratio >= 0) || !std::isfinite(min_area_ratio))
    throw InvalidInput("degenerate_faces: min_area_ratio must be finite and >= 0, got " +
                       std::to_string(min_area_ratio));
  if (!(min_angle >= 0) || !std::isfinite(min_angle))
    throw InvalidInput("degenerate_faces: min_angle must be finite and >= 0, got " +
                       std::to_string(min_angle));
  return find_degenerate(V, F, min_area_ratio, min_angle);
}

RepairResult repair(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                    const Eigen::MatrixXi& F, const RepairOptions& options) {
  validate_pair(V, V_reference, F, "repair");
  if (options.max_iterations < 0)
    throw InvalidInput("repair: max_iterations must be >= 0, got " +
                       std::to_string(options.max_iterations));
  if (options.rings < 0)
    throw InvalidInput("repair: rings must be >= 0, got " + std::to_string(options.rings));
  if (options.max_extra_rings < 0)
    throw InvalidInput("repair: max_extra_rings must be >= 0, got " + std::to_string(options.max_extra_rings));
  if (!(options.step > 0 && options.step <= 1))
    throw InvalidInput("repair: step must be in (0, 1], got " + std::to_string(options.step));
  if (!(options.min_cos >= -1.0 && options.min_cos < 1.0))
    throw InvalidInput("repair: min_cos must be in [-1, 1), got " + std::to_string(options.min_cos));
  const Eigen::VectorXi& locked = options.locked;
  if (locked.size() != 0) {
    if (locked.size() != V.rows()) {
      std::ostringstream msg;
      msg << "repair: locked must be empty or have " << V.rows() << " entries, got "
          << locked.size();
      throw InvalidInput(msg.str());
    }
    for (Eigen::Index v = 0; v < locked.size(); ++v)
      if (locked[v] != 0 && locked[v] != 1) {
        std::ostringstream msg;
        msg << "repair: locked must hold 0 or 1, entry " << v << " is " << locked[v];
        throw InvalidInput(msg.str());
      }
  }

  RepairResult result;
  result.V = V;
  const FaceTriangulation mesh(F);
  DefectTracker defects(V_reference, F, mesh, locked, options.min_cos);
  defects.detect_all(V, options.intersections ? &*options.intersections : nullptr);
  result.intersections_before = defects.intersections();
  result.flipped_before = defects.flipped();
  result.degenerate_before = defects.degenerate();
  std::vector<int> offending = defects.offending();

  if (!offending.empty() && options.max_iterations > 0) {
    const VertexRings neighbours = face_side_neighbours(F, V.rows());
    const Eigen::SparseMatrix<double> laplacian = uniform_laplacian(neighbours);
    const CompressedLists faces_of = vertex_faces(F, V.rows());
    Eigen::MatrixXd D = V - V_reference;
    const double settled = 1e-6 * (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
    std::vector<char> region(static_cast<std::size_t>(V.rows()), 0);
    std::vector<Eigen::Index> members;
    Eigen::MatrixXd H;
    Eigen::Index previous = std::numeric_limits<Eigen::Index>::max();
    int extra = 0;  // rings the whole region grew by when a round did not lessen the faults

    for (int iteration = 1; iteration <= options.max_iterations && !offending.empty();
         ++iteration) {
      const Eigen::Index targets = static_cast<Eigen::Index>(offending.size());
      std::vector<char> grown = region;
      if (targets >= previous && extra < options.max_extra_rings) {
        add_rings(members, 1, neighbours, locked, grown);
        ++extra;
      }
      previous = targets;
      std::vector<Eigen::Index> seeds;
      for (int f : offending)
        for (int k = 0; k < face_size(F, f); ++k) seeds.push_back(F(f, k));
      add_rings(seeds, options.rings, neighbours, locked, grown);

      if (grown != region || members.empty()) {
        region.swap(grown);
        members.clear();
        for (std::size_t v = 0; v < region.size(); ++v)
          if (region[v]) members.push_back(static_cast<Eigen::Index>(v));
        if (members.empty()) break;  // every vertex that could help is locked
        H = smooth_displacement(members, region, neighbours, laplacian, D);
      }

      std::vector<int> changed;
      for (std::size_t i = 0; i < members.size(); ++i) {
        const Eigen::Index v = members[i];
        // Within `settled` of its smooth displacement a vertex takes it and stops moving,
        // so later rounds re-examine only the faces still on their way.
        const Eigen::RowVector3d to_smooth = H.row(static_cast<Eigen::Index>(i)) - D.row(v);
        if (to_smooth.squaredNorm() <= settled * settled)
          D.row(v) = H.row(static_cast<Eigen::Index>(i));
        else
          D.row(v) += options.step * to_smooth;
        const Eigen::RowVector3d moved = V_reference.row(v) + D.row(v);
        if (moved == result.V.row(v)) continue;
        result.V.row(v) = moved;
        changed.insert(changed.end(), faces_of[v].begin(), faces_of[v].end());
      }
      std::sort(changed.begin(), changed.end());
      changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
      result.iterations = iteration;
      defects.update(result.V, changed);
      offending = defects.offending();
    }
  }

  result.intersections_after = defects.intersections();
  result.intersecting_pairs = defects.pairs();
  result.flipped_after = defects.flipped();
  result.degenerate_after = defects.degenerate();
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (result.V.row(v) != V.row(v)) ++result.moved_vertices;
  return result;
}

namespace {

// The vertices that differ between A and B, in patches connected along face sides.
std::vector<std::vector<Eigen::Index>> moved_patches(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                                     const VertexRings& neighbours) {
  std::vector<char> seen(static_cast<std::size_t>(A.rows()), 0);
  std::vector<std::vector<Eigen::Index>> patches;
  for (Eigen::Index v = 0; v < A.rows(); ++v) {
    if (seen[v] || A.row(v) == B.row(v)) continue;
    patches.emplace_back();
    std::vector<Eigen::Index> stack{v};
    seen[v] = 1;
    while (!stack.empty()) {
      const Eigen::Index u = stack.back();
      stack.pop_back();
      patches.back().push_back(u);
      for (const Eigen::Index w : neighbours[static_cast<std::size_t>(u)])
        if (!seen[w] && A.row(w) != B.row(w)) {
          seen[w] = 1;
          stack.push_back(w);
        }
    }
  }
  return patches;
}

// Moves `members` of V by place(a), a in [0, 1] (place(0) leaves them where they are),
// with the largest a that bisection (steps halvings) finds leaving their faces no more
// faulty (self-intersecting pairs plus faces flipped against V_reference) than at a = 0.
template <class Place>
void move_while_clean(Eigen::MatrixXd& V, const std::vector<Eigen::Index>& members, const CompressedLists& faces_of,
                      const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F, const FaceTriangulation& mesh,
                      int steps, double min_cos, const Place& place) {
  std::vector<int> faces, triangles;
  for (const Eigen::Index v : members) faces.insert(faces.end(), faces_of[v].begin(), faces_of[v].end());
  std::sort(faces.begin(), faces.end());
  faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
  for (int f : faces)
    for (int t = mesh.first[f]; t < mesh.first[f + 1]; ++t) triangles.push_back(t);
  const auto faults = [&] {
    std::size_t n = self_intersecting_pairs(V, mesh, &triangles).size();
    for (int f : faces) n += face_flipped(V, V_reference, F, f, min_cos);
    return n;
  };
  const std::size_t allowed = faults();
  place(1.0);
  if (faults() <= allowed) return;
  double lo = 0, hi = 1;
  for (int k = 0; k < steps; ++k) {
    const double mid = 0.5 * (lo + hi);
    place(mid);
    (faults() <= allowed ? lo : hi) = mid;
  }
  place(lo);
}

// Each patch of `repaired` moved back towards `held` as far as its faces stay as clean
// (see repair_releasing_locks).
Eigen::MatrixXd blend_back(const Eigen::MatrixXd& repaired, const Eigen::MatrixXd& held,
                           const Eigen::MatrixXd& V_reference, const Eigen::MatrixXi& F,
                           const FaceTriangulation& mesh, const VertexRings& neighbours, int steps,
                           double min_cos) {
  const CompressedLists faces_of = vertex_faces(F, repaired.rows());
  Eigen::MatrixXd V = repaired;
  for (const auto& members : moved_patches(repaired, held, neighbours))
    move_while_clean(V, members, faces_of, V_reference, F, mesh, steps, min_cos, [&](double a) {
      for (const Eigen::Index v : members) V.row(v) = repaired.row(v) + a * (held.row(v) - repaired.row(v));
    });
  return V;
}

// Each vertex marked in `last` that `repaired` holds away from `held` pulled back with its
// rings (ReleaseOptions::pin_rings; a locked vertex still at its place stays), as far as
// the faces around it stay as clean as before the pull.
Eigen::MatrixXd pull_pins_back(const Eigen::MatrixXd& repaired, const Eigen::MatrixXd& held,
                               const Eigen::VectorXi& last, const Eigen::VectorXi& locked,
                               const Eigen::MatrixXd& V_reference,
                               const Eigen::MatrixXi& F, const FaceTriangulation& mesh,
                               const VertexRings& neighbours, int pin_rings, int steps, double min_cos) {
  const CompressedLists faces_of = vertex_faces(F, repaired.rows());
  Eigen::MatrixXd V = repaired;
  for (Eigen::Index pin = 0; pin < V.rows(); ++pin) {
    if (last[pin] != 1 || V.row(pin) == held.row(pin)) continue;
    const Eigen::RowVector3d correction = held.row(pin) - V.row(pin);
    std::vector<Eigen::Index> members;
    std::vector<double> weights;
    std::vector<Eigen::RowVector3d> start;
    const auto rings = grow_rings(neighbours, {pin}, pin_rings);
    for (std::size_t r = 0; r < rings.size(); ++r)
      for (const Eigen::Index v : rings[r]) {
        if (r > 0 && locked[v] == 1 && V.row(v) == held.row(v)) continue;
        members.push_back(v);
        weights.push_back(1.0 - static_cast<double>(r) / (pin_rings + 1));
        start.push_back(V.row(v));
      }
    move_while_clean(V, members, faces_of, V_reference, F, mesh, steps, min_cos, [&](double a) {
      for (std::size_t i = 0; i < members.size(); ++i) V.row(members[i]) = start[i] + a * weights[i] * correction;
    });
  }
  return V;
}

}  // namespace

RepairResult repair_releasing_locks(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                                    const Eigen::MatrixXi& F, const RepairOptions& options,
                                    const ReleaseOptions& release) {
  if (release.rounds < 0)
    throw InvalidInput("repair_releasing_locks: rounds must be >= 0, got " + std::to_string(release.rounds));
  if (release.rings < 1)
    throw InvalidInput("repair_releasing_locks: rings must be >= 1, got " + std::to_string(release.rings));
  if (release.pin_rings < 0)
    throw InvalidInput("repair_releasing_locks: pin_rings must be >= 0, got " + std::to_string(release.pin_rings));
  if (release.blend_steps < 0)
    throw InvalidInput("repair_releasing_locks: blend_steps must be >= 0, got " +
                       std::to_string(release.blend_steps));
  const bool has_last = release.last.size() > 0;
  if (has_last && release.last.size() != V.rows())
    throw InvalidInput("repair_releasing_locks: last must be empty or have " + std::to_string(V.rows()) +
                       " entries, got " + std::to_string(release.last.size()));
  if (options.locked.size() == 0) return repair(V, V_reference, F, options);
  RepairOptions counting = options;
  counting.max_iterations = 0;
  RepairResult out = repair(V, V_reference, F, counting);  // validates; counts V's faults
  const auto faults = [](const RepairResult& r) { return r.intersections_after + r.flipped_after; };
  const Eigen::Index held_faults = faults(out);
  if (held_faults == 0 || release.rounds == 0) return out;

  const VertexRings neighbours = face_side_neighbours(F, V.rows());
  RepairOptions freed = options;
  for (int round = 0; round < release.rounds && faults(out) > 0; ++round) {
    std::vector<Eigen::Index> seeds;
    const auto add_face = [&](int f) {
      for (int k = 0; k < face_size(F, f); ++k) seeds.push_back(F(f, k));
    };
    for (const auto& pair : out.intersecting_pairs) {
      add_face(pair.first);
      add_face(pair.second);
    }
    const Eigen::VectorXi flipped = find_flipped(out.V, V_reference, F, options.min_cos);
    for (Eigen::Index k = 0; k < flipped.size(); ++k) add_face(flipped[k]);
    bool released = false;
    for (const auto& ring : grow_rings(neighbours, seeds, release.rings * (round + 1)))
      for (const Eigen::Index v : ring)
        if (freed.locked[v] == 1 && (!has_last || release.last[v] == 0 || 2 * round >= release.rounds)) {
          freed.locked[v] = 0;
          released = true;
        }
    if (!released) continue;
    freed.intersections = out.intersecting_pairs;
    RepairResult again = repair(out.V, V_reference, F, freed);
    if (faults(again) >= faults(out)) continue;
    out.V = std::move(again.V);
    out.intersections_after = again.intersections_after;
    out.intersecting_pairs = std::move(again.intersecting_pairs);
    out.flipped_after = again.flipped_after;
    out.degenerate_after = again.degenerate_after;
    out.iterations += again.iterations;
  }
  if (faults(out) < held_faults && release.blend_steps > 0) {
    const FaceTriangulation mesh(F);
    out.V = blend_back(out.V, V, V_reference, F, mesh, neighbours, release.blend_steps, options.min_cos);
    if (has_last && release.pin_rings > 0)
      out.V = pull_pins_back(out.V, V, release.last, options.locked, V_reference, F, mesh, neighbours,
                             release.pin_rings, release.blend_steps, options.min_cos);
    out.intersecting_pairs = self_intersecting_pairs(out.V, mesh, nullptr);
    out.intersections_after = static_cast<Eigen::Index>(out.intersecting_pairs.size());
    out.flipped_after = find_flipped(out.V, V_reference, F, options.min_cos).size();
    out.degenerate_after = find_degenerate(out.V, F, kMinAreaRatio, kMinAngle).size();
  }
  out.moved_vertices = 0;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (out.V.row(v) != V.row(v)) ++out.moved_vertices;
  return out;
}

}  // namespace head_recon
