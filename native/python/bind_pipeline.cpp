// Python binding of the whole fit: fit_head (its options are bound with fit_steps.h). The
// report stays a dict: the JSON report_json writes, the same as the CLI's --report file.
#include <string>
#include <utility>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/pipeline.h"

HEAD_RECON_BINDINGS(pipeline, 3) {
  namespace py = pybind11;
  using namespace head_recon;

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
