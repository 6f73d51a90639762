#include <string>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/pipeline.h"

HEAD_RECON_BINDINGS(pipeline) {
  namespace py = pybind11;
  using namespace head_recon;
  m.def(
      "fit_head",
      [](const Mesh& scan, const Landmarks& landmarks, const HeadTemplate& t, int subdivision_levels,
         const std::string& mode, double max_fit_distance, bool output_in_scan_frame) {
        FitOptions options;
        options.subdivision_levels = subdivision_levels;
        if (mode == "normal") {
          options.mode = ProjectionMode::normal;
        } else if (mode == "cylindrical") {
          options.mode = ProjectionMode::cylindrical;
        } else {
          throw InvalidInput("fit_head: mode must be 'normal' or 'cylindrical', got '" + mode + "'");
        }
        options.max_fit_distance = max_fit_distance;
        options.output_in_scan_frame = output_in_scan_frame;
        FitResult fit;
        {
          py::gil_scoped_release release;
          fit = fit_head(scan, landmarks, t, options);
        }
        const FitReport& r = fit.report;
        py::dict seconds;
        for (const StageTime& s : r.seconds) seconds[py::str(s.stage)] = s.seconds;
        py::dict residuals;
        for (const auto& [name, d] : r.landmark_residuals) residuals[py::str(name)] = d;
        py::dict report;
        report["seconds"] = seconds;
        report["total_seconds"] = r.total_seconds;
        report["scan_vertices"] = r.scan_vertices;
        report["scan_faces"] = r.scan_faces;
        report["scan_was_point_cloud"] = r.scan_was_point_cloud;
        report["holes_filled"] = r.holes_filled;
        report["scale"] = r.scan_to_generic.scale;
        report["registration_rms"] = r.registration_rms;
        report["estimated_key_points"] = r.estimated_key_points;
        report["fine_fit_moved"] = r.fine_fit_moved;
        report["scan_to_result"] = py::dict(py::arg("mean") = r.scan_to_result_mean,
                                            py::arg("p95") = r.scan_to_result_p95, py::arg("max") = r.scan_to_result_max);
        report["result_to_scan"] = py::dict(py::arg("mean") = r.result_to_scan_mean,
                                            py::arg("p95") = r.result_to_scan_p95, py::arg("max") = r.result_to_scan_max);
        report["self_intersections"] = r.intersections;
        report["flipped"] = r.flipped;
        report["landmark_residuals"] = residuals;
        report["topology_identical"] = r.topology_identical;
        return py::make_tuple(std::move(fit.mesh), fit.fitted, report);
      },
      py::arg("scan"), py::arg("landmarks"), py::arg("template"), py::arg("subdivision_levels") = 1,
      py::arg("mode") = "normal", py::arg("max_fit_distance") = FitOptions{}.max_fit_distance,
      py::arg("output_in_scan_frame") = true,
      "The whole fit: the template fitted to a scan (mesh or point cloud) from its landmarks.\n"
      "Returns (mesh, fitted, report): the result with the template's subdivided topology,\n"
      "a #V int array (1 where the fine fit moved the vertex onto the scan) and a report dict\n"
      "(seconds per stage, distances, landmark residuals, self_intersections, flipped,\n"
      "topology_identical). Raises InvalidInput (a ValueError) with what to fix. The GIL is\n"
      "released while it runs.");
}
