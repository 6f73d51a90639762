#pragma once
// The whole fit (DESIGN.md pipeline): scan + landmarks + template -> a head with the
// template's (subdivided) topology. Chains the steps of fit_steps.h, timing each stage;
// each stage's own header documents its method.

#include <Eigen/Core>
#include <string>

#include "head_recon/fit_steps.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"
#include "head_recon/mesh.h"

namespace head_recon {

/// The report as one JSON object (the keys the CLI's --report file and the Python
/// binding's report dict share): seconds per stage, counts, registration, fine-fit counts,
/// distances, self-intersections and flips before and after repair, landmark residuals,
/// topology. indent < 0 writes one line.
std::string report_json(const FitReport& report, int indent = -1);

struct FitResult {
  Mesh mesh;  ///< the template's subdivided topology; UVs carried
  Eigen::VectorXi fitted;  ///< #V, 1 where the fine fit moved the vertex onto the scan
  FitReport report;
};

/// Fits the template to a scan (a mesh, or a point cloud that is reconstructed first) from
/// its landmarks (in the scan's frame; key points missing from them are estimated by the
/// template's rule). Throws InvalidInput with a message that says what to fix (empty scan,
/// too few or degenerate landmarks, landmarks far off the scan, a scale that suggests the
/// wrong units), SolverError if a numerical stage fails. Checks after the registration
/// (scan -> template similarity from the registration landmarks):
/// - stated units: when landmarks.units is set it must be a length unit (m, cm, mm, in,
///   ft or their long forms), and the registration scale must be within a factor
///   (registration_checks.units_factor, 3) of the one those units imply for a head of the
///   template's size (t.units); beyond that the stated units are not the data's (a head
///   1000 times too large or small for them);
/// - head size: the registered scan's bounding-box diagonal must be within a factor
///   (head_size_factor, 20) of the template's (else the scan and the landmarks are in
///   different units or frames);
/// - on the surface: a registration landmark more than max_landmark_distance (1 cm,
///   template units) from the scan is named; when none is that close the scan has no
///   surface in front of the face.
/// Stages, timed into report.seconds and reported to options.progress in this order:
/// fill_holes (a mesh) or reconstruct (a cloud), each with the registration before it;
/// register (the scan into the template's frame and its BVH); feature_points; rough_fit;
/// nonrigid_fit; subdivide; fine_fit (the first pass); seam_smoothing (pinning, the further
/// passes and the smoothing); repair; measure. Throws Cancelled when options.progress
/// returns false.
FitResult fit_head(const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t,
                   const FitOptions& options = {});

}  // namespace head_recon
