// ScanSurface (ray casts and closest points on an Embree BVH) and the distance metrics.
#include <limits>
#include <utility>

#include "bindings.h"
#include "head_recon/distance.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace {

namespace py = pybind11;
using namespace head_recon;

constexpr double kInf = std::numeric_limits<double>::infinity();

py::dict stats_dict(const DistanceStats& s) {
  py::dict d;
  d["count"] = s.count;
  d["mean"] = s.mean;
  d["rms"] = s.rms;
  d["p95"] = s.p95;
  d["max"] = s.max;
  return d;
}

DistanceOptions distance_options(Eigen::Index samples, unsigned seed, double max_distance) {
  DistanceOptions options;
  options.samples = samples;
  options.seed = seed;
  options.max_distance = max_distance;
  return options;
}

}  // namespace

HEAD_RECON_BINDINGS(scan_surface) {
  py::class_<ScanSurface>(m, "ScanSurface",
                          "A triangle or quad-dominant mesh with an Embree BVH: ray casts and "
                          "exact closest points. Build once, query many times.")
      .def(py::init<const Eigen::MatrixXd&, const Eigen::MatrixXi&>(), py::arg("V"), py::arg("F"),
           py::call_guard<py::gil_scoped_release>(),
           "Build from V (#V by 3) and F (#F by 3 or 4; -1 pads triangles). Raises InvalidInput "
           "for empty input, NaN/Inf, bad indices, or a point cloud (no faces).")
      .def(py::init([](const Mesh& mesh) { return ScanSurface(mesh.V, mesh.F); }), py::arg("mesh"),
           py::call_guard<py::gil_scoped_release>(), "Build from a Mesh.")
      .def(
          "cast_rays",
          [](const ScanSurface& s, const Eigen::MatrixXd& origins,
             const Eigen::MatrixXd& directions, double t_min, double t_max) {
            auto hits =
                python::without_gil([&] { return s.cast_rays(origins, directions, t_min, t_max); });
            py::dict d;
            d["hit"] = std::move(hits.hit);
            d["triangles"] = std::move(hits.triangles);
            d["distances"] = std::move(hits.distances);
            d["points"] = std::move(hits.points);
            d["barycentric"] = std::move(hits.barycentric);
            d["normals"] = std::move(hits.normals);
            return d;
          },
          py::arg("origins"), py::arg("directions"), py::arg("t_min") = 0.0,
          py::arg("t_max") = kInf,
          "First hits of rays (#R by 3 origins and directions; directions are normalised). "
          "Returns a dict: hit (#R bool), triangles (#R, -1 for a miss), distances (#R, inf "
          "for a miss), points (#R by 3), barycentric (#R by 2 (u, v)), normals (#R by 3).")
      .def(
          "closest_points",
          [](const ScanSurface& s, const Eigen::MatrixXd& queries, double max_distance) {
            auto closest =
                python::without_gil([&] { return s.closest_points(queries, max_distance); });
            py::dict d;
            d["points"] = std::move(closest.points);
            d["distances"] = std::move(closest.distances);
            d["triangles"] = std::move(closest.triangles);
            d["barycentric"] = std::move(closest.barycentric);
            return d;
          },
          py::arg("queries"), py::arg("max_distance") = kInf,
          "Exact closest surface points of #Q by 3 queries. Returns a dict: points (#Q by 3), "
          "distances (#Q), triangles (#Q, -1 if none within max_distance), barycentric "
          "(#Q by 2).")
      .def_property_readonly("n_vertices", &ScanSurface::n_vertices)
      .def_property_readonly("n_triangles", &ScanSurface::n_triangles)
      .def_property_readonly("vertices", &ScanSurface::vertices, "#V by 3")
      .def_property_readonly("triangles", &ScanSurface::triangles, "#T by 3")
      .def_property_readonly("face_of_triangle", &ScanSurface::face_of_triangle,
                             "#T: source face of every triangle")
      .def_property_readonly(
          "bounds",
          [](const ScanSurface& s) {
            return py::make_tuple(Eigen::Vector3d(s.bounds().min()),
                                  Eigen::Vector3d(s.bounds().max()));
          },
          "(min, max) corners of the axis-aligned bounds");

  m.def(
      "distance_stats", [](const Eigen::VectorXd& d) { return stats_dict(distance_stats(d)); },
      py::arg("distances"),
      "count, mean, rms, p95, max of the finite distances (inf entries are left out).");
  m.def("sample_surface", &sample_surface, py::arg("mesh"), py::arg("count"), py::arg("seed") = 1,
        py::call_guard<py::gil_scoped_release>(),
        "count points (#count by 3) uniform by area on the mesh's faces; same seed, same points.");
  m.def("point_distances", &point_distances, py::arg("points"), py::arg("surface"),
        py::call_guard<py::gil_scoped_release>(),
        "Distance of each point (#P by 3) to the closest point of the surface (#P).");
  m.def(
      "one_way_distance",
      [](const Mesh& from, const ScanSurface& to, Eigen::Index samples, unsigned seed,
         double max_distance) {
        auto stats = python::without_gil([&] {
          return one_way_distance(from, to, distance_options(samples, seed, max_distance));
        });
        return stats_dict(stats);
      },
      py::arg("mesh"), py::arg("surface"), py::arg("samples") = 0, py::arg("seed") = 1,
      py::arg("max_distance") = kInf,
      "Stats of distances from the mesh's vertices (samples=0) or surface samples to the "
      "surface; points farther than max_distance are left out.");
  m.def(
      "two_way_distance",
      [](const Mesh& a, const Mesh& b, Eigen::Index samples, unsigned seed, double max_distance) {
        auto d = python::without_gil(
            [&] { return two_way_distance(a, b, distance_options(samples, seed, max_distance)); });
        py::dict out;
        out["a_to_b"] = stats_dict(d.a_to_b);
        out["b_to_a"] = stats_dict(d.b_to_a);
        return out;
      },
      py::arg("a"), py::arg("b"), py::arg("samples") = 0, py::arg("seed") = 1,
      py::arg("max_distance") = kInf, "one_way_distance in both directions between two meshes.");
}
