// Python bindings of the reconstruction stage: NormalOrientation, ReconstructOptions,
// ReconstructResult, poisson_depth_for_resolution, reconstruct_surface.
#include <optional>

#include "bindings.h"
#include "head_recon/reconstruct.h"

HEAD_RECON_BINDINGS(reconstruct, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  py::enum_<NormalOrientation>(
      m, "NormalOrientation",
      "How estimated normals are given a sign (normals passed in are used as given).")
      .value("towards_viewpoint", NormalOrientation::towards_viewpoint,
             "Every normal points towards ReconstructOptions.viewpoint: right for a scan seen "
             "from one side (a front-only face scan), wrong for a scan that surrounds the head.")
      .value("consistent", NormalOrientation::consistent,
             "Signs propagated over a minimum spanning tree of tangent planes, then flipped as a "
             "whole so the normals point away from the centroid: for scans seen from all sides.");

  Struct<ReconstructOptions>(m, "ReconstructOptions", "Options of reconstruct_surface.")
      .field("depth", &ReconstructOptions::depth,
             "Poisson octree depth; 0 chooses it from target_resolution.")
      .field("cell_factor", &ReconstructOptions::cell_factor,
             "With depth 0, the finest Poisson cell may be up to this many target resolutions "
             "(> 0); the trimming keeps the resolution itself.")
      .field("target_resolution", &ReconstructOptions::target_resolution,
             "Desired edge length in the scan's units; 0: 1/200 of the bounding-box diagonal "
             "(for a face scan, diagonal about 0.33 m, 1.65 mm: depth 8). fit_head gives the "
             "median facial edge of the fitted mesh in the scan's units.")
      .field("max_depth", &ReconstructOptions::max_depth,
             "Deepest octree ever used; the thesis found 10 sufficient for head scans.")
      .field("density_trim_quantile", &ReconstructOptions::density_trim_quantile,
             "Vertices whose Poisson density (samples supporting them) is in this lowest "
             "quantile are removed; 0 keeps them all. In [0, 1).")
      .field("trim_distance", &ReconstructOptions::trim_distance,
             "Vertices farther than this from every input point are removed (Poisson closes the "
             "surface behind a front-only scan). 0: 1.5 times the target resolution or 3 times "
             "the mean spacing of the points, whichever is larger.")
      .field("merge_fraction", &ReconstructOptions::merge_fraction,
             "Points are merged per voxel of this fraction of the finest Poisson cell (positions "
             "and normals averaged) before the solve; 0 keeps every point. In [0, 1].")
      .field("min_component_fraction", &ReconstructOptions::min_component_fraction,
             "Connected pieces with fewer triangles than this fraction of the largest piece are "
             "removed. In [0, 1].")
      .field("viewpoint", &ReconstructOptions::viewpoint,
             "Where the scanner stood; NaN: in front of the cloud along +z, 10 bounding-box "
             "diagonals beyond its bounds (nearly parallel projection).")
      .field("orientation", &ReconstructOptions::orientation,
             "NormalOrientation of estimated normals")
      .field("normal_neighbours", &ReconstructOptions::normal_neighbours,
             "Neighbours used to estimate a normal by a local plane fit (>= 3).")
      .field("threads", &ReconstructOptions::threads,
             "Threads for the Poisson solve; 0: all hardware threads, and never more than the "
             "hardware has. Open3D's OpenMP threads spin between parallel loops unless the "
             "process was started with OMP_WAIT_POLICY=passive: on a busy machine more than one "
             "thread can then be slower than one.");

  Struct<ReconstructResult>(m, "ReconstructResult", "Result of reconstruct_surface.")
      .field("mesh", &ReconstructResult::mesh, "triangles (#F by 3), vertex normals N")
      .field("depth", &ReconstructResult::depth, "octree depth used")
      .field("merged_points", &ReconstructResult::merged_points,
             "points given to the Poisson solve")
      .field("seconds_normals", &ReconstructResult::seconds_normals,
             "normal estimation and orientation")
      .field("seconds_poisson", &ReconstructResult::seconds_poisson,
             "Poisson solve and surface extraction")
      .field("seconds_trim", &ReconstructResult::seconds_trim,
             "density, distance and component trimming")
      .field("removed_low_density", &ReconstructResult::removed_low_density,
             "vertices removed by the density quantile")
      .field("removed_far", &ReconstructResult::removed_far,
             "vertices removed as far from every point")
      .field("removed_small_components", &ReconstructResult::removed_small_components,
             "triangles removed in small pieces");

  m.def("poisson_depth_for_resolution", &poisson_depth_for_resolution, py::arg("extent"),
        py::arg("target_resolution"), py::arg("max_depth"),
        "Octree depth for a cloud of bounding-box largest side `extent`: the smallest depth d\n"
        "whose finest cell, extent * 1.1 / 2^d, is at most target_resolution, clamped to\n"
        "[5, max_depth]. Raises InvalidInput unless extent and target_resolution are finite and\n"
        "> 0 and max_depth >= 1.");

  m.def(
      "reconstruct_surface",
      [](const Eigen::MatrixXd& points, const std::optional<Eigen::MatrixXd>& normals,
         const ReconstructOptions& options) {
        return reconstruct_surface(points, normals.value_or(Eigen::MatrixXd()), options);
      },
      py::arg("points"), py::arg("normals") = py::none(), python::options_arg<ReconstructOptions>(),
      Release(),
      "Triangle mesh through the points (#P by 3) by screened Poisson reconstruction; returns a\n"
      "ReconstructResult. normals: #P by 3 oriented normals, or None to estimate them (a plane\n"
      "fit over normal_neighbours points, oriented as options.orientation says). Parts with\n"
      "low sample density, parts far from every input point and small pieces are removed.\n"
      "Raises InvalidInput for fewer than 100 points, NaN/Inf, a normals array of another\n"
      "shape, points that are all collinear or coplanar, or options out of range; SolverError\n"
      "if Open3D fails or nothing is left after trimming.");
}
