// Python bindings of the reconstruction stage: reconstruct_surface,
// poisson_depth_for_resolution.
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/reconstruct.h"

HEAD_RECON_BINDINGS(reconstruct) {
  namespace py = pybind11;
  using namespace head_recon;

  m.def(
      "reconstruct_surface",
      [](const Eigen::MatrixXd& points, std::optional<Eigen::MatrixXd> normals, int depth,
         double target_resolution, int max_depth, double density_trim_quantile,
         double trim_distance, double min_component_fraction,
         std::optional<Eigen::Vector3d> viewpoint, const std::string& orientation,
         int normal_neighbours, int threads, double merge_fraction) {
        ReconstructOptions options;
        options.depth = depth;
        options.target_resolution = target_resolution;
        options.max_depth = max_depth;
        options.density_trim_quantile = density_trim_quantile;
        options.trim_distance = trim_distance;
        options.min_component_fraction = min_component_fraction;
        if (viewpoint) options.viewpoint = *viewpoint;
        if (orientation == "towards_viewpoint") {
          options.orientation = NormalOrientation::towards_viewpoint;
        } else if (orientation == "consistent") {
          options.orientation = NormalOrientation::consistent;
        } else {
          throw InvalidInput(
              "reconstruct_surface: orientation must be 'towards_viewpoint' or "
              "'consistent', got '" +
              orientation + "'");
        }
        options.normal_neighbours = normal_neighbours;
        options.threads = threads;
        options.merge_fraction = merge_fraction;
        auto result = python::without_gil([&] {
          return reconstruct_surface(points, normals ? *normals : Eigen::MatrixXd(), options);
        });
        py::dict report;
        report["depth"] = result.depth;
        report["merged_points"] = result.merged_points;
        report["seconds_normals"] = result.seconds_normals;
        report["seconds_poisson"] = result.seconds_poisson;
        report["seconds_trim"] = result.seconds_trim;
        report["removed_low_density"] = result.removed_low_density;
        report["removed_far"] = result.removed_far;
        report["removed_small_components"] = result.removed_small_components;
        report["vertices"] = result.mesh.V.rows();
        report["triangles"] = result.mesh.F.rows();
        return py::make_tuple(std::move(result.mesh), report);
      },
      py::arg("points"), py::arg("normals") = py::none(), py::arg("depth") = 0,
      py::arg("target_resolution") = 0.0, py::arg("max_depth") = 10,
      py::arg("density_trim_quantile") = 0.02, py::arg("trim_distance") = 0.0,
      py::arg("min_component_fraction") = 0.01, py::arg("viewpoint") = py::none(),
      py::arg("orientation") = "towards_viewpoint", py::arg("normal_neighbours") = 30,
      py::arg("threads") = 0, py::arg("merge_fraction") = 1.0,
      "Triangle mesh through a point cloud (#P by 3) by screened Poisson reconstruction.\n"
      "normals: #P by 3 or None (estimated; oriented towards `viewpoint`, default in front\n"
      "along +z, or 'consistent' for a scan from all sides). depth 0 chooses the octree depth\n"
      "from target_resolution (default 1/200 of the bounding-box diagonal), at most max_depth.\n"
      "Points are merged per voxel of merge_fraction times the finest cell (0: all kept).\n"
      "Low-density parts and parts farther than trim_distance from every point are removed.\n"
      "Returns (mesh, report dict). Raises InvalidInput for fewer than 100 points, NaN/Inf,\n"
      "mismatched normals, a collinear or coplanar cloud; SolverError if Open3D fails.");

  m.def("poisson_depth_for_resolution", &poisson_depth_for_resolution, py::arg("extent"),
        py::arg("target_resolution"), py::arg("max_depth") = 10,
        "Smallest octree depth whose finest cell (extent * 1.1 / 2^depth) is at most\n"
        "target_resolution, clamped to [5, max_depth].");
}
