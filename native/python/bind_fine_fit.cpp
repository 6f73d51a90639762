// Python binding of the fine fit: fine_fit.
#include <string>
#include <utility>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/fine_fit.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

HEAD_RECON_BINDINGS(fine_fit) {
  namespace py = pybind11;
  using namespace head_recon;

  m.def(
      "fine_fit",
      [](const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
         const std::string& mode, double max_distance, const Eigen::Vector3d& axis_origin,
         double max_normal_angle_deg, int smoothing_iterations) {
        FineFitOptions options;
        if (mode == "normal") {
          options.mode = ProjectionMode::normal;
        } else if (mode == "cylindrical") {
          options.mode = ProjectionMode::cylindrical;
        } else {
          throw InvalidInput("fine_fit: mode must be 'normal' or 'cylindrical', got '" + mode +
                             "'");
        }
        options.max_distance = max_distance;
        options.axis_origin = axis_origin;
        options.max_normal_angle_deg = max_normal_angle_deg;
        options.smoothing_iterations = smoothing_iterations;
        auto result = python::without_gil([&] { return fine_fit(mesh, region, scan, options); });
        py::dict d;
        d["V"] = std::move(result.V);
        d["moved"] = std::move(result.moved);
        d["distance"] = std::move(result.distance);
        d["n_moved"] = result.n_moved;
        d["n_no_hit"] = result.n_no_hit;
        d["n_too_far"] = result.n_too_far;
        d["n_rejected_normal"] = result.n_rejected_normal;
        return d;
      },
      py::arg("mesh"), py::arg("region"), py::arg("scan"), py::arg("mode") = "normal",
      py::arg("max_distance") = 0.01, py::arg("axis_origin") = Eigen::Vector3d::Zero().eval(),
      py::arg("max_normal_angle_deg") = 60.0, py::arg("smoothing_iterations") = 0,
      "Move the region's vertices (region: #V, 1 = may move) of the subdivided generic onto\n"
      "the scan (a ScanSurface) along the vertex normal (mode 'normal') or the ray from the\n"
      "cylinder centre line (through axis_origin along +y) through the vertex (mode\n"
      "'cylindrical'), casting both ways and taking the nearer acceptable hit. A vertex moves\n"
      "only if its hit is closer than max_distance and the scan triangle's normal is within\n"
      "max_normal_angle_deg of the vertex normal (sign ignored). smoothing_iterations passes\n"
      "average the displacements of moved neighbours. Returns a dict: V (#V by 3), moved\n"
      "(#V int32), distance (#V), n_moved, n_no_hit, n_too_far, n_rejected_normal. Raises\n"
      "InvalidInput for an invalid mesh, region or options.");
}
