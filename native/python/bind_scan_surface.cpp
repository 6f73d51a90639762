// Python bindings of the scan surface (ray casts and closest points on an Embree BVH) and of
// the distance metrics: SurfaceBuild, RayHit, RayHits, ClosestPoints, ScanSurface,
// DistanceStats, DistanceOptions, TwoWayDistance and the distance functions.
//
// Scalar arguments with a default in the header (t_min, t_max, max_distance, seed, build) are
// bound as overloads without them, so that default stays in the header.
#include "bindings.h"
#include "head_recon/distance.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

HEAD_RECON_BINDINGS(scan_surface, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  py::enum_<SurfaceBuild>(m, "SurfaceBuild",
                          "How much work the BVH build spends to make later queries fast.")
      .value("many_queries", SurfaceBuild::many_queries,
             "Embree's high-quality (spatial-split) build: for a surface asked hundreds of "
             "thousands of queries.")
      .value("few_queries", SurfaceBuild::few_queries,
             "Embree's low-quality build: about 3 times faster to build, for a surface asked a "
             "few thousand queries (back-projection, fine fitting).");

  Struct<RayHit>(m, "RayHit",
                 "First hit of one ray. On a miss: hit False, triangle -1, distance inf, the "
                 "vectors NaN.")
      .field("hit", &RayHit::hit, "whether the ray met the surface")
      .field("triangle", &RayHit::triangle, "index into ScanSurface.triangles")
      .field("distance", &RayHit::distance, "along the unit direction")
      .field("point", &RayHit::point, "(3,) the hit point")
      .field("barycentric", &RayHit::barycentric,
             "(u, v): point = (1-u-v) a + u b + v c for the triangle's corners (a, b, c)")
      .field("normal", &RayHit::normal,
             "Unit geometric normal (b-a) x (c-a) / |...|, i.e. oriented by the triangle's "
             "winding.");

  Struct<RayHits>(m, "RayHits", "First hits of #R rays, row r for ray r; misses as in RayHit.")
      .field("hit", &RayHits::hit, "#R bool")
      .field("triangles", &RayHits::triangles, "#R, -1 for a miss")
      .field("distances", &RayHits::distances, "#R, inf for a miss")
      .field("points", &RayHits::points, "#R by 3, NaN for a miss")
      .field("barycentric", &RayHits::barycentric, "#R by 2 (u, v), NaN for a miss")
      .field("normals", &RayHits::normals, "#R by 3 unit geometric normals, NaN for a miss");

  Struct<ClosestPoints>(m, "ClosestPoints",
                        "Closest surface points of #Q query points, row q for query q. A query "
                        "with no surface within max_distance has triangle -1, distance inf and "
                        "NaN point and barycentric.")
      .field("points", &ClosestPoints::points, "#Q by 3")
      .field("distances", &ClosestPoints::distances, "#Q Euclidean distances")
      .field("triangles", &ClosestPoints::triangles,
             "#Q indices into ScanSurface.triangles, -1 if none within reach")
      .field("barycentric", &ClosestPoints::barycentric, "#Q by 2 (u, v) as in RayHit");

  py::class_<ScanSurface>(m, "ScanSurface",
                          "A triangle or quad-dominant mesh with an Embree BVH for ray casts and "
                          "closest-point queries. Build once, query many times.")
      .def(py::init<const Eigen::MatrixXd&, const Eigen::MatrixXi&>(), py::arg("V"), py::arg("F"),
           Release(),
           "Builds the BVH over V (#V by 3) and F (#F by 3 triangles, or #F by 4 quad-dominant\n"
           "with -1 padding triangles; quads are split along the 0-2 diagonal). Raises\n"
           "InvalidInput if V is empty or holds NaN/Inf, if F has no faces (a point cloud\n"
           "cannot be queried: reconstruct a surface first) or out-of-range indices;\n"
           "SolverError if Embree fails.")
      .def(py::init<const Eigen::MatrixXd&, const Eigen::MatrixXi&, SurfaceBuild>(), py::arg("V"),
           py::arg("F"), py::arg("build"), Release(),
           "As above; `build` trades build time against query time, answers are the same.")
      .def(py::init([](const Mesh& mesh) { return ScanSurface(mesh.V, mesh.F); }), py::arg("mesh"),
           Release(), "Builds from a Mesh's V and F.")
      .def("cast_ray",
           py::overload_cast<const Eigen::Vector3d&, const Eigen::Vector3d&, double, double>(
               &ScanSurface::cast_ray, py::const_),
           py::arg("origin"), py::arg("direction"), py::arg("t_min"), py::arg("t_max"),
           "First hit (a RayHit) of the ray origin + t * direction/|direction| with t in\n"
           "[t_min, t_max]. Raises InvalidInput for a zero or non-finite direction, a non-finite\n"
           "origin, or t_min < 0, t_min > t_max or NaN bounds.")
      .def(
          "cast_ray",
          [](const ScanSurface& s, const Eigen::Vector3d& origin,
             const Eigen::Vector3d& direction) { return s.cast_ray(origin, direction); },
          py::arg("origin"), py::arg("direction"), "As above, over the whole ray (t >= 0).")
      .def(
          "cast_rays",
          [](const ScanSurface& s, const Eigen::MatrixXd& origins,
             const Eigen::MatrixXd& directions) { return s.cast_rays(origins, directions); },
          py::arg("origins"), py::arg("directions"), Release(),
          "First hits (RayHits) of #R rays (origins and directions #R by 3), in parallel, over\n"
          "the whole rays. Raises InvalidInput for mismatched shapes or any ray cast_ray rejects\n"
          "(the message names the row).")
      .def(
          "cast_rays",
          [](const ScanSurface& s, const Eigen::MatrixXd& origins,
             const Eigen::MatrixXd& directions,
             double t_min) { return s.cast_rays(origins, directions, t_min); },
          py::arg("origins"), py::arg("directions"), py::arg("t_min"), Release(),
          "As above, for t >= t_min.")
      .def("cast_rays", &ScanSurface::cast_rays, py::arg("origins"), py::arg("directions"),
           py::arg("t_min"), py::arg("t_max"), Release(), "As above, for t in [t_min, t_max].")
      .def(
          "closest_points",
          [](const ScanSurface& s, const Eigen::MatrixXd& queries) {
            return s.closest_points(queries);
          },
          py::arg("queries"), Release(),
          "Exact closest surface points (ClosestPoints) of each query (#Q by 3), in parallel.\n"
          "Raises InvalidInput if queries is not #Q by 3 or holds NaN/Inf.")
      .def("closest_points", &ScanSurface::closest_points, py::arg("queries"),
           py::arg("max_distance"), Release(),
           "As above, among the triangles within max_distance; raises InvalidInput if\n"
           "max_distance is negative or NaN.")
      .def_property_readonly("n_vertices", &ScanSurface::n_vertices)
      .def_property_readonly("n_triangles", &ScanSurface::n_triangles)
      .def_property_readonly("vertices", &ScanSurface::vertices, "#V by 3, as given")
      .def_property_readonly("triangles", &ScanSurface::triangles, "#T by 3")
      .def_property_readonly("face_of_triangle", &ScanSurface::face_of_triangle,
                             "#T: the row of the F given to the constructor that each triangle "
                             "came from")
      .def_property_readonly(
          "bounds",
          [](const ScanSurface& s) {
            return py::make_tuple(Eigen::Vector3d(s.bounds().min()),
                                  Eigen::Vector3d(s.bounds().max()));
          },
          "(min, max) corners of the axis-aligned bounds of the vertices");

  Struct<DistanceStats>(m, "DistanceStats",
                        "Summary of a set of distances. count is the number of finite distances "
                        "the figures describe; entries that are inf (no surface within reach) "
                        "are left out of all of them.")
      .field("count", &DistanceStats::count, "finite distances described")
      .field("mean", &DistanceStats::mean, "mean")
      .field("rms", &DistanceStats::rms, "root mean square")
      .field("p95", &DistanceStats::p95, "nearest-rank 95th percentile")
      .field("max", &DistanceStats::max, "maximum");

  Struct<DistanceOptions>(m, "DistanceOptions", "Options of one_way_distance and two_way_distance.")
      .field("samples", &DistanceOptions::samples,
             "Points measured on the `from` mesh: 0 uses its vertices (works for point clouds "
             "too), n > 0 samples n points uniformly by area on its faces.")
      .field("seed", &DistanceOptions::seed, "seed of the surface samples")
      .field("max_distance", &DistanceOptions::max_distance,
             "Points farther than this from the target count as having no surface behind them "
             "and are left out of the stats (the count says how many remained).");

  Struct<TwoWayDistance>(m, "TwoWayDistance", "Distances in both directions between two meshes.")
      .field("a_to_b", &TwoWayDistance::a_to_b, "DistanceStats from a to b")
      .field("b_to_a", &TwoWayDistance::b_to_a, "DistanceStats from b to a");

  m.def("distance_stats", &distance_stats, py::arg("distances"),
        "Mean, RMS, nearest-rank P95 and max (DistanceStats) of the finite entries of distances\n"
        "(#D). If no entry is finite, count is 0 and the figures are inf. Raises InvalidInput\n"
        "if distances is empty or holds NaN or negative values.");
  m.def(
      "sample_surface",
      [](const Mesh& mesh, Eigen::Index count) { return sample_surface(mesh, count); },
      py::arg("mesh"), py::arg("count"), Release(),
      "count points drawn uniformly by area from the faces of mesh (#count by 3), the same\n"
      "points for the same seed on every platform. Raises InvalidInput if the mesh is invalid,\n"
      "has no faces or only zero-area faces, or count is negative.");
  m.def("sample_surface", &sample_surface, py::arg("mesh"), py::arg("count"), py::arg("seed"),
        Release(), "As above, with the seed given.");
  m.def("point_distances", &point_distances, py::arg("points"), py::arg("surface"), Release(),
        "Distance of each point (#P by 3) to the closest point of the surface (#P). Raises\n"
        "InvalidInput if points is not #P by 3 or holds NaN/Inf.");
  m.def("one_way_distance", &one_way_distance, py::arg("mesh"), py::arg("surface"),
        python::options_arg<DistanceOptions>(), Release(),
        "DistanceStats of the distances from the mesh (its vertices, or surface samples per\n"
        "options) to the closest points of the surface. Raises InvalidInput if the mesh is\n"
        "invalid, or sampling is asked of a point cloud, or max_distance is negative.");
  m.def("two_way_distance", &two_way_distance, py::arg("a"), py::arg("b"),
        python::options_arg<DistanceOptions>(), Release(),
        "one_way_distance from a to b and from b to a (a TwoWayDistance), with the same options.\n"
        "Both meshes must have faces (each is the target once); raises InvalidInput otherwise.");
}
