// Python bindings of the whole fit: FitOptions and fit_head. The report stays a dict: the
// JSON report_json writes, the same as the CLI's --report file.
#include <string>
#include <utility>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/pipeline.h"

HEAD_RECON_BINDINGS(pipeline, 2) {
  namespace py = pybind11;
  using namespace head_recon;

  python::Struct<FitOptions>(m, "FitOptions",
                             "Options of fit_head (its progress callback is fit_head's own "
                             "`progress` argument).")
      .field("subdivision_levels", &FitOptions::subdivision_levels,
             "Catmull-Clark (quads) or Loop levels")
      .field("mode", &FitOptions::mode, "fine-fit projection (ProjectionMode)")
      .field("max_fit_distance", &FitOptions::max_fit_distance,
             "Fine fit distance threshold in generic units (metres): a vertex farther than this "
             "from the scan along its ray stays where the non-rigid fit put it. The non-rigid "
             "fit leaves the face within a fraction of a millimetre of the scan, so the "
             "projection only closes the last millimetre; a larger threshold lets rays reach "
             "across holes.")
      .field("fine_fit_passes", &FitOptions::fine_fit_passes,
             "Fine fit passes (>= 1). Each pass after the first carries the facial vertices "
             "still unmoved by the seam's displacement field and projects them from there; one "
             "seam smoothing of the union of the passes' vertices follows the last pass. Passes "
             "stop early when one moves no vertex.")
      .field("nonrigid", &FitOptions::nonrigid,
             "Non-rigid closest-point fit of the rough-fitted template's facial vertices, before "
             "the subdivision; False skips it (the fine fit then starts from the subdivided "
             "rough fit).")
      .field("nonrigid_options", &FitOptions::nonrigid_options,
             "NonrigidFitOptions of the non-rigid fit")
      .field("back_of_head_proportion", &FitOptions::back_of_head_proportion,
             "side-view proportion for the 10 back points")
      .field("pin_key_points", &FitOptions::pin_key_points,
             "The vertices of the facial key points the landmarks give go to the landmark's "
             "closest point on the scan after the fine fit (when that is within 5 mm and not on "
             "the scan's border), instead of where the projection along their normal put them.")
      .field("max_hole_edges", &FitOptions::max_hole_edges,
             "scan holes bounded by more edges stay open")
      .field("reconstruction_threads", &FitOptions::reconstruction_threads,
             "Open3D Poisson threads for point clouds")
      .field("output_in_scan_frame", &FitOptions::output_in_scan_frame,
             "False: leave the result in generic space");

  m.def(
      "fit_head",
      [](const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t,
         const FitOptions& given, const py::object& progress) {
        FitOptions options = given;
        // The callback runs on this thread with the GIL released around the fit: take it
        // back for the call. A callback that raises stops the fit like one returning False.
        std::string callback_error;
        if (!progress.is_none()) {
          options.progress = [&progress, &callback_error](const std::string& stage,
                                                          double fraction) {
            py::gil_scoped_acquire gil;
            try {
              return progress(stage, fraction).cast<bool>();
            } catch (py::error_already_set& e) {
              callback_error = e.what();
              return false;
            } catch (const py::cast_error&) {
              callback_error = "the progress callback must return True (go on) or False (stop)";
              return false;
            }
          };
        }
        FitResult fit;
        {
          py::gil_scoped_release release;
          try {
            fit = fit_head(scan, landmarks, t, options);
          } catch (const Cancelled&) {
            if (callback_error.empty()) throw;
            throw Cancelled("fit: cancelled: " + callback_error);
          }
        }
        py::object report = py::module_::import("json").attr("loads")(report_json(fit.report));
        return py::make_tuple(std::move(fit.mesh), std::move(fit.fitted), report);
      },
      py::arg("scan"), py::arg("landmarks"), py::arg("template"),
      python::options_arg<FitOptions>(), py::arg("progress") = py::none(),
      "The whole fit: the template fitted to a scan (mesh or point cloud) from its landmarks\n"
      "(in the scan's frame). Returns (mesh, fitted, report): the result with the template's\n"
      "subdivided topology, a #V int array (1 where the fine fit moved the vertex onto the\n"
      "scan) and the report as a dict (seconds per stage, distances, landmark residuals,\n"
      "self-intersections, flips, topology_identical: the keys of the CLI's --report file).\n"
      "Raises InvalidInput (a ValueError) with what to fix, SolverError if a numerical stage\n"
      "fails. progress, if given, is called as progress(stage, fraction) after each stage and\n"
      "must return True to go on; False (or raising) stops the fit with Cancelled. The GIL is\n"
      "released while it runs, except in progress.");
}
