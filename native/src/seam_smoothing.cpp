#include "head_recon/seam_smoothing.h"

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/parallel.h"
#include "head_recon/topology.h"

namespace head_recon {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

const std::string kWhere = "smooth_seam";

void validate(const Eigen::MatrixXi& F, const MatrixXd& V_before, const MatrixXd& V_after,
              const Eigen::VectorXi& refined, const SeamSmoothingOptions& options) {
  if (V_before.cols() != 3 || V_before.rows() == 0)
    throw InvalidInput(kWhere + ": V_before must be #V by 3 with #V > 0 (got " +
                       std::to_string(V_before.rows()) + " by " + std::to_string(V_before.cols()) +
                       ")");
  if (V_after.rows() != V_before.rows() || V_after.cols() != 3)
    throw InvalidInput(kWhere + ": V_after must have the shape of V_before (" +
                       std::to_string(V_before.rows()) + " by 3, got " +
                       std::to_string(V_after.rows()) + " by " + std::to_string(V_after.cols()) +
                       ")");
  if (!V_before.allFinite()) throw InvalidInput(kWhere + ": V_before holds NaN or Inf");
  if (!V_after.allFinite()) throw InvalidInput(kWhere + ": V_after holds NaN or Inf");
  if (refined.size() != V_before.rows())
    throw InvalidInput(kWhere + ": refined has " + std::to_string(refined.size()) +
                       " entries for " + std::to_string(V_before.rows()) + " vertices");
  for (Index v = 0; v < refined.size(); ++v)
    if (refined(v) != 0 && refined(v) != 1)
      throw InvalidInput(kWhere + ": refined(" + std::to_string(v) + ") is " +
                         std::to_string(refined(v)) + "; use 0 (un-refined) or 1 (refined)");
  if (F.cols() != 3 && F.cols() != 4)
    throw InvalidInput(kWhere + ": F must be #F by 3 or #F by 4 (got " + std::to_string(F.cols()) +
                       " columns)");
  for (Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < face_size(F, f); ++k)
      if (F(f, k) < 0 || F(f, k) >= V_before.rows())
        throw InvalidInput(kWhere + ": face " + std::to_string(f) + " has vertex index " +
                           std::to_string(F(f, k)) + " outside [0, " +
                           std::to_string(V_before.rows()) + ")");
  if (options.followers.size() != 0) {
    if (options.followers.size() != V_before.rows())
      throw InvalidInput(kWhere + ": followers has " + std::to_string(options.followers.size()) +
                         " entries for " + std::to_string(V_before.rows()) +
                         " vertices; give one per vertex, or none for all");
    for (Index v = 0; v < options.followers.size(); ++v)
      if (options.followers(v) != 0 && options.followers(v) != 1)
        throw InvalidInput(kWhere + ": followers(" + std::to_string(v) + ") is " +
                           std::to_string(options.followers(v)) + "; use 0 or 1");
  }
  if (options.rings < 0) throw InvalidInput(kWhere + ": rings must be >= 0");
  if (options.iterations < 0) throw InvalidInput(kWhere + ": iterations must be >= 0");
  if (options.max_centres < 4)
    throw InvalidInput(kWhere +
                       ": max_centres must be >= 4 (the RBF's linear polynomial "
                       "needs 4 centres)");
}

// Up to `limit` of the given points in farthest-point order from the first, skipping
// points within `tolerance` of one already chosen. Returns indices into `points`.
std::vector<Index> farthest_points(const MatrixXd& points, Index limit, double tolerance) {
  std::vector<Index> chosen;
  Eigen::VectorXd distance =
      Eigen::VectorXd::Constant(points.rows(), std::numeric_limits<double>::infinity());
  Index next = 0;
  while (static_cast<Index>(chosen.size()) < limit) {
    chosen.push_back(next);
    distance = distance.cwiseMin((points.rowwise() - points.row(next)).rowwise().norm());
    const double farthest = distance.maxCoeff(&next);
    if (farthest <= tolerance) break;
  }
  return chosen;
}

}  // namespace

SeamSmoothingResult smooth_seam(const Eigen::MatrixXi& F, const MatrixXd& V_before,
                                const MatrixXd& V_after, const Eigen::VectorXi& refined,
                                const SeamSmoothingOptions& options) {
  validate(F, V_before, V_after, refined, options);
  const Index vertex_count = V_before.rows();
  if ((refined.array() == 1).count() == 0)
    throw InvalidInput(kWhere + ": no vertex is marked refined; mark the fitted vertices");
  const VertexRings neighbours = face_side_neighbours(F, vertex_count);
  const auto is_refined = [&](Index v) { return refined(v) == 1; };

  std::vector<Index> border;
  for (Index v = 0; v < vertex_count; ++v) {
    if (!is_refined(v)) continue;
    const auto& around = neighbours[static_cast<std::size_t>(v)];
    if (std::any_of(around.begin(), around.end(), [&](Index n) { return !is_refined(n); }))
      border.push_back(v);
  }
  if (border.empty())
    throw InvalidInput(kWhere +
                       ": no border between refined and un-refined vertices (every vertex is "
                       "refined, or no refined vertex shares an edge with an un-refined one)");

  // Step 1 (thesis 3.8.1): the border's displacement field moves the un-refined part.
  MatrixXd border_positions(static_cast<Index>(border.size()), 3);
  for (std::size_t k = 0; k < border.size(); ++k)
    border_positions.row(static_cast<Index>(k)) = V_before.row(border[k]);
  const double extent =
      (border_positions.colwise().maxCoeff() - border_positions.colwise().minCoeff()).norm();
  const std::vector<Index> picked =
      farthest_points(border_positions, options.max_centres, 1e-9 * extent);
  MatrixXd centres(static_cast<Index>(picked.size()), 3);
  MatrixXd displacements(static_cast<Index>(picked.size()), 3);
  for (std::size_t k = 0; k < picked.size(); ++k) {
    const Index v = border[static_cast<std::size_t>(picked[k])];
    centres.row(static_cast<Index>(k)) = V_before.row(v);
    displacements.row(static_cast<Index>(k)) = V_after.row(v) - V_before.row(v);
  }
  RbfDeformer field;
  try {
    field.fit(centres, displacements, options.rbf);
  } catch (const InvalidInput& error) {
    throw InvalidInput(kWhere + ": the " + std::to_string(picked.size()) +
                       " distinct border vertices cannot drive the RBF field: " + error.what());
  }

  const auto follows = [&](Index v) {
    return !is_refined(v) && (options.followers.size() == 0 || options.followers(v) == 1);
  };
  std::vector<Index> unrefined;  // the followers
  for (Index v = 0; v < vertex_count; ++v)
    if (follows(v)) unrefined.push_back(v);
  MatrixXd positions(static_cast<Index>(unrefined.size()), 3);
  for (std::size_t k = 0; k < unrefined.size(); ++k)
    positions.row(static_cast<Index>(k)) = V_before.row(unrefined[k]);
  const MatrixXd moved = field.evaluate(positions);

  SeamSmoothingResult result;
  result.V = V_after;
  for (std::size_t k = 0; k < unrefined.size(); ++k)
    result.V.row(unrefined[k]) += moved.row(static_cast<Index>(k));

  // Rings of un-refined vertices around the border.
  std::vector<std::vector<Index>> rings =
      grow_rings(neighbours, border, options.rings, (refined.array() == 0).cast<int>());
  result.ring = Eigen::VectorXi::Constant(vertex_count, -1);
  for (std::size_t r = 0; r < rings.size(); ++r)
    for (const Index v : rings[r]) result.ring(v) = static_cast<int>(r);

  // Step 2 (thesis 3.8.2): neighbour averaging, ring by ring from ring 1 (the border is
  // refined); refined vertices (and non-followers) stay put.
  for (std::size_t r = 1; r < rings.size(); ++r) {
    std::vector<Index>& members = rings[r];
    members.erase(
        std::remove_if(members.begin(), members.end(), [&](Index v) { return !follows(v); }),
        members.end());
    MatrixXd averaged(static_cast<Index>(members.size()), 3);
    for (int pass = 0; pass < options.iterations; ++pass) {
      parallel_for(static_cast<std::ptrdiff_t>(members.size()), [&](std::ptrdiff_t begin,
                                                                    std::ptrdiff_t end) {
        for (std::ptrdiff_t k = begin; k < end; ++k) {
          const auto& around =
              neighbours[static_cast<std::size_t>(members[static_cast<std::size_t>(k)])];
          Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
          for (const Index n : around) sum += result.V.row(n);
          averaged.row(k) = sum / static_cast<double>(around.size());
        }
      });
      for (std::size_t k = 0; k < members.size(); ++k)
        result.V.row(members[k]) = averaged.row(static_cast<Index>(k));
    }
  }

  result.border = Eigen::Map<const Eigen::Matrix<Index, Eigen::Dynamic, 1>>(
                      border.data(), static_cast<Index>(border.size()))
                      .cast<int>();
  return result;
}

}  // namespace head_recon
