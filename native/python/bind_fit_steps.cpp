// Python bindings of the fit's options (fit_steps.h): RegistrationChecks, CloudCropOptions,
// PinOptions, FitOptions (every stage's options nested) and check_fit_options.
#include "bindings.h"
#include "head_recon/fit_steps.h"

HEAD_RECON_BINDINGS(fit_steps, 2) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;

  Struct<RegistrationChecks>(
      m, "RegistrationChecks",
      "What register_landmarks accepts as a registration of the scan on the template.")
      .field("max_rms_fraction", &RegistrationChecks::max_rms_fraction,
             "The registration's RMS residual may be at most this fraction of the face's size "
             "(the bounding-box diagonal of the template's registration landmarks); more means "
             "the landmarks do not match the template's layout (wrong order or names). > 0.")
      .field("units_factor", &RegistrationChecks::units_factor,
             "Stated units (Landmarks.units) must give a head within this factor of the "
             "template's size; beyond it the stated units are not the data's (mm vs m is 1000). "
             ">= 1.")
      .field("head_size_factor", &RegistrationChecks::head_size_factor,
             "The registered scan's bounding-box diagonal must be within this factor of the "
             "template's, else the scan and the landmarks are in different units or frames. >= 1.")
      .field("max_landmark_distance", &RegistrationChecks::max_landmark_distance,
             "Farthest a registration landmark may be from the scan surface once registered "
             "(template units); place_feature_points names one beyond it. > 0.");

  Struct<CloudCropOptions>(m, "CloudCropOptions",
                           "Which points of a point cloud prepare_surface reconstructs.")
      .field("margin", &CloudCropOptions::margin,
             "The points within this margin of the bounding box of the template's facial region, "
             "registered on the landmarks, are reconstructed (template units; the non-rigid fit "
             "matches within max_distance_start at most). >= 0.")
      .field("min_points", &CloudCropOptions::min_points,
             "Fewer points there than this is an error: the landmarks are not on the cloud. "
             ">= 100 (reconstruct_surface's own minimum).");

  Struct<PinOptions>(m, "PinOptions",
                     "Where pin_key_points puts the vertices of the given facial key points.")
      .field("max_distance", &PinOptions::max_distance,
             "Farthest the landmark's closest scan point may be for its vertex to be put there "
             "(template units). >= 0.")
      .field("on_border_distance", &PinOptions::on_border_distance,
             "... and when that point is on the scan's border (a hole's rim, the crop), only "
             "when within this: a landmark on the rim (a nose wing by a nostril hole) is there, "
             "one over the hole is not. >= 0.")
      .field("spread", &PinOptions::spread,
             "A pinned vertex's move carries the surface around it along, over this many times "
             "the move's length along the surface (0: the pinned vertex alone); the neighbours "
             "on the scan go back onto it. >= 0.")
      .field("spread_min_radius", &PinOptions::spread_min_radius,
             "The least reach of that spread (template units). >= 0.")
      .field("min_separation", &PinOptions::min_separation,
             "The pairs that meet on a shut eye or a closed mouth are pinned at least this far "
             "apart along their direction on the generic (template units), each moved half "
             "the shortfall. >= 0.")
      .field("outline", &PinOptions::outline,
             "The face outline's points (iBUG 0-16) are pinned too, at the scan's closest "
             "point of their place on the outline; false leaves them to the non-rigid fits, "
             "where they slide along the jaw line.");

  Struct<FitOptions>(m, "FitOptions",
                     "Options of fit_head: what the fit does, then every stage's own options as "
                     "the fit uses them (the progress callback is fit_head's `progress`).")
      .field("subdivide", &FitOptions::subdivide,
             "SubdivideOptions: Catmull-Clark (quads) or Loop levels of the result, 0 to 3 here; "
             "the template and the rough fit are subdivided alike.")
      .field("nonrigid", &FitOptions::nonrigid,
             "Non-rigid closest-point fit of the rough-fitted template's facial vertices, before "
             "the subdivision; False skips it (the fine fit then starts from the subdivided "
             "rough fit).")
      .field("fine_fit_passes", &FitOptions::fine_fit_passes,
             "Fine fit passes (>= 1). Each pass after the first carries the facial vertices "
             "still unmoved by the seam's displacement field (seam_carry) and projects them "
             "from there; one seam smoothing (seam_smoothing) of the union of the passes' "
             "vertices follows the last pass. Passes stop early when one moves no vertex.")
      .field("pin_key_points", &FitOptions::pin_key_points,
             "The vertices of the facial key points the landmarks give go to the landmark's "
             "closest point on the scan after the first fine-fit pass (within the limits of "
             "pin), instead of where the projection along their normal put them.")
      .field("inherit_groups", &FitOptions::inherit_groups,
             "Template vertex groups kept as the generic wherever the scan has surface: what the "
             "user excludes (hair or a cap over the scalp, a collar over the neck, props). Names "
             "must be the template's vertex groups.")
      .field("coarse_groups", &FitOptions::coarse_groups,
             "Template vertex groups fitted by the first non-rigid fit alone, not refined or "
             "projected (the generic's ears). Names that are not vertex groups are ignored.")
      .field("rigid_groups", &FitOptions::rigid_groups,
             "Template vertex groups whose fitted shape is replaced, part by connected part, by "
             "the generic's under the similarity that best maps it onto the fit: the part keeps "
             "its place, size and turn and the generic's clean shape (the generic's ears, a thin "
             "shell that folds through itself when projected). Unknown names are ignored.")
      .field("rigid_blend_rings", &FitOptions::rigid_blend_rings,
             "Rings from a rigid part's border over which the fit blends into the carried shape (>= 1).")
      .field("back_of_head_proportion", &FitOptions::back_of_head_proportion,
             "side-view proportion for the 10 back points")
      .field("output_in_scan_frame", &FitOptions::output_in_scan_frame,
             "False: leave the result in generic space")
      .field("registration", &FitOptions::registration,
             "RegisterOptions: scan -> template similarity from the landmarks")
      .field("registration_checks", &FitOptions::registration_checks, "RegistrationChecks")
      .field("fill_holes", &FitOptions::fill_holes,
             "FillHolesOptions: a mesh scan's holes; boundary loops of more than max_hole_edges "
             "stay open.")
      .field("decimate_above", &FitOptions::decimate_above,
             "A mesh scan of more triangles than this (after the hole filling) is fitted on a copy "
             "decimated to about decimate_to (decimate); 0 never decimates.")
      .field("decimate_to", &FitOptions::decimate_to, "triangles of the decimated copy (>= 100)")
      .field("cloud_crop", &FitOptions::cloud_crop, "CloudCropOptions")
      .field("reconstruct", &FitOptions::reconstruct,
             "ReconstructOptions: a point cloud's surface. target_resolution 0 gives the median "
             "facial edge of the fitted mesh in the scan's units (the trimming's reach); depth 0 "
             "takes cells up to cloud_cell_edges such edges.")
      .field("cloud_cell_edges", &FitOptions::cloud_cell_edges,
             "A point cloud's Poisson depth when reconstruct.depth and target_resolution are 0: "
             "the smallest whose finest cell is at most this many median facial edges (> 0).")
      .field("backproject", &FitOptions::backproject,
             "BackprojectOptions: the facial non-key feature points onto the scan along the "
             "front view; a hit farther than max_distance from the derived point is a miss.")
      .field("nonrigid_fit", &FitOptions::nonrigid_fit,
             "NonrigidFitOptions: the non-rigid fit (used when nonrigid is True).")
      .field("nonrigid_rest_rough", &FitOptions::nonrigid_rest_rough,
             "The first non-rigid fit's stiffness term keeps the edges of the generic plus this "
             "share (0 to 1) of the rough fit's displacement: 1 keeps the rough fit's folds, 0 "
             "the generic's shape.")
      .field("refine", &FitOptions::refine,
             "A second non-rigid fit, of the subdivided fit's vertices (nonrigid_refine), before "
             "the fine fit; False skips it.")
      .field("nonrigid_refine", &FitOptions::nonrigid_refine,
             "NonrigidFitOptions: the refinement of the subdivided fit (used when refine is True).")
      .field("fine_fit", &FitOptions::fine_fit,
             "FineFitOptions: every fine-fit pass. mode is the projection; max_distance "
             "(template units, metres): a vertex farther than this from the scan along its ray "
             "stays where the non-rigid fit put it. rejected_triangles is set by the fit (the "
             "scan boundary's triangles).")
      .field("pin", &FitOptions::pin, "PinOptions: used when pin_key_points is True")
      .field("seam_carry", &FitOptions::seam_carry,
             "SeamSmoothingOptions of the field that carries the facial vertices not yet fitted "
             "between fine-fit passes; followers is set by the fit.")
      .field("seam_smoothing", &FitOptions::seam_smoothing,
             "SeamSmoothingOptions: the last smoothing of the whole seam, from the positions "
             "before the fine fit.")
      .field("repair", &FitOptions::repair,
             "RepairOptions: both repair passes. locked and intersections are set by the fit.")
      .field("repair_retry_rings", &FitOptions::repair_retry_rings,
             "When the repair leaves faults it is run again from this many rings around each "
             "fault (instead of repair.rings), kept only if it leaves none; <= repair.rings: no "
             "retry.")
      .field("repair_fallback_rings", &FitOptions::repair_fallback_rings,
             "When faults remain after the retry, the repair is run again with the region free to "
             "grow this many rings, and that result kept only if it leaves none; "
             "<= repair.max_extra_rings: no such attempt.")
      .field("unfollowed_distance", &FitOptions::unfollowed_distance,
             "The report counts the scan's points farther than this from the result (template units, > 0; "
             "5 mm on the generic head): surface the head does not follow (shoulders, hair, props).")
      .field("repair_release", &FitOptions::repair_release,
             "ReleaseOptions: faults the locks hold in place after both repair passes are "
             "repaired with the locks near them released, each released patch blended back "
             "towards its locked positions as far as it stays clean (rounds = 0 keeps every "
             "lock).");

  m.def("check_fit_options", &check_fit_options, py::arg("options"),
        "Raises InvalidInput naming the field when options are out of the ranges FitOptions\n"
        "documents (the stages check their own options when they run; fit_head checks these\n"
        "first).");
}
