#include <string>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/pipeline.h"

HEAD_RECON_BINDINGS(pipeline) {
  namespace py = pybind11;
  using namespace head_recon;
  py::dict defaults;
  const FitOptions d;
  defaults["subdivision_levels"] = d.subdivide.levels;
  defaults["mode"] = d.fine_fit.mode == ProjectionMode::normal ? "normal" : "cylindrical";
  defaults["max_fit_distance"] = d.fine_fit.max_distance;
  defaults["back_of_head_proportion"] = d.back_of_head_proportion;
  defaults["fine_fit_passes"] = d.fine_fit_passes;
  defaults["pin_key_points"] = d.pin_key_points;
  m.attr("FIT_DEFAULTS") = defaults;
  m.def(
      "fit_head",
      [](const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t, int subdivision_levels,
         const std::string& mode, double max_fit_distance, bool output_in_scan_frame, py::object progress,
         double back_of_head_proportion, int fine_fit_passes, bool pin_key_points) {
        FitOptions options;
        options.subdivide.levels = subdivision_levels;
        if (mode == "normal") {
          options.fine_fit.mode = ProjectionMode::normal;
        } else if (mode == "cylindrical") {
          options.fine_fit.mode = ProjectionMode::cylindrical;
        } else {
          throw InvalidInput("fit_head: mode must be 'normal' or 'cylindrical', got '" + mode + "'");
        }
        options.fine_fit.max_distance = max_fit_distance;
        options.output_in_scan_frame = output_in_scan_frame;
        options.back_of_head_proportion = back_of_head_proportion;
        options.fine_fit_passes = fine_fit_passes;
        options.pin_key_points = pin_key_points;
        // The callback runs on this thread with the GIL released around the fit: take it
        // back for the call. A callback that raises stops the fit like one returning False.
        std::string callback_error;
        if (!progress.is_none()) {
          options.progress = [&progress, &callback_error](const std::string& stage, double fraction) {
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
        return py::make_tuple(std::move(fit.mesh), fit.fitted, report);
      },
      py::arg("scan"), py::arg("landmarks"), py::arg("template"), py::arg("subdivision_levels") = 1,
      py::arg("mode") = "normal", py::arg("max_fit_distance") = FitOptions{}.fine_fit.max_distance,
      py::arg("output_in_scan_frame") = true, py::arg("progress") = py::none(),
      py::arg("back_of_head_proportion") = FitOptions{}.back_of_head_proportion,
      py::arg("fine_fit_passes") = FitOptions{}.fine_fit_passes,
      py::arg("pin_key_points") = FitOptions{}.pin_key_points,
      "The whole fit: the template fitted to a scan (mesh or point cloud) from its landmarks.\n"
      "Returns (mesh, fitted, report): the result with the template's subdivided topology,\n"
      "a #V int array (1 where the fine fit moved the vertex onto the scan) and a report dict\n"
      "(seconds per stage, distances, landmark residuals, self_intersections, flipped,\n"
      "topology_identical; the same keys as the CLI's --report file). Raises InvalidInput\n"
      "(a ValueError) with what to fix. progress, if given, is called as progress(stage,\n"
      "fraction) after each stage and must return True to go on; False (or raising) stops\n"
      "the fit with Cancelled. The GIL is released while it runs, except in progress.");
}
