// Python binding of the non-rigid closest-point fit: find_scan_boundary, nonrigid_fit.
#include <utility>

#include "bindings.h"
#include "head_recon/mesh.h"
#include "head_recon/nonrigid_fit.h"
#include "head_recon/scan_surface.h"

HEAD_RECON_BINDINGS(nonrigid_fit) {
  namespace py = pybind11;
  using namespace head_recon;

  m.def(
      "find_scan_boundary",
      [](const ScanSurface& scan) {
        const ScanBoundary b = find_scan_boundary(scan);
        py::dict d;
        d["vertices"] = b.vertices;
        d["triangles"] = b.triangles;
        d["edges"] = b.edges;
        return d;
      },
      py::arg("scan"),
      "The open boundary of a ScanSurface: a dict with vertices (#V int32, 1 on a boundary\n"
      "edge), triangles (#T int32, 1 for a triangle with a boundary vertex) and edges (the\n"
      "number of boundary edges).");

  m.def(
      "nonrigid_fit",
      [](const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
         const Eigen::VectorXi& constraint_vertices, const Eigen::MatrixXd& constraint_targets,
         const std::vector<double>& stiffness, int iterations_per_step, double max_distance_start,
         double max_distance_end, double max_normal_angle_deg, double constraint_weight,
         double anchor_weight) {
        NonrigidFitOptions options;
        options.stiffness = stiffness;
        options.iterations_per_step = iterations_per_step;
        options.max_distance_start = max_distance_start;
        options.max_distance_end = max_distance_end;
        options.max_normal_angle_deg = max_normal_angle_deg;
        options.constraint_weight = constraint_weight;
        options.anchor_weight = anchor_weight;
        auto result = python::without_gil([&] {
          return nonrigid_fit(mesh, region, scan, find_scan_boundary(scan), constraint_vertices,
                              constraint_targets, options);
        });
        py::dict d;
        d["V"] = std::move(result.V);
        d["matched"] = std::move(result.matched);
        d["n_matched"] = result.n_matched;
        d["n_rejected_boundary"] = result.n_rejected_boundary;
        d["n_rejected_normal"] = result.n_rejected_normal;
        d["n_rejected_far"] = result.n_rejected_far;
        d["rounds"] = result.rounds;
        return d;
      },
      py::arg("mesh"), py::arg("region"), py::arg("scan"),
      py::arg("constraint_vertices") = Eigen::VectorXi(),
      py::arg("constraint_targets") = Eigen::MatrixXd(0, 3),
      py::arg("stiffness") = NonrigidFitOptions{}.stiffness,
      py::arg("iterations_per_step") = NonrigidFitOptions{}.iterations_per_step,
      py::arg("max_distance_start") = NonrigidFitOptions{}.max_distance_start,
      py::arg("max_distance_end") = NonrigidFitOptions{}.max_distance_end,
      py::arg("max_normal_angle_deg") = NonrigidFitOptions{}.max_normal_angle_deg,
      py::arg("constraint_weight") = NonrigidFitOptions{}.constraint_weight,
      py::arg("anchor_weight") = NonrigidFitOptions{}.anchor_weight,
      "Non-rigid closest-point fit of a mesh to a ScanSurface: the region's vertices (region:\n"
      "#V, 1 = matched) are pulled to their closest scan points (pairs on the scan boundary,\n"
      "with disagreeing normals or beyond a threshold shrinking from max_distance_start to\n"
      "max_distance_end are rejected), regularised by an edge term weighted by the decreasing\n"
      "stiffness schedule; constraint_vertices (#K) are held towards constraint_targets (#K\n"
      "by 3). Returns a dict: V (#V by 3), matched (#V int32), n_matched, n_rejected_boundary,\n"
      "n_rejected_normal, n_rejected_far, rounds. Raises ValueError for invalid input.");
}
