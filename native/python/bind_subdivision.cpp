// Python bindings of the subdivision stage: loop_subdivide, catmull_clark_subdivide and
// subdivide (scheme chosen from the faces).
#include <optional>
#include <string>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/subdivision.h"

HEAD_RECON_BINDINGS(subdivision) {
  namespace py = pybind11;
  using namespace head_recon;

  py::class_<SubdivisionResult>(m, "SubdivisionResult",
                                "Result of loop_subdivide, catmull_clark_subdivide, subdivide.")
      .def_readonly("mesh", &SubdivisionResult::mesh,
                    "the subdivided Mesh (triangles after Loop, quads after Catmull-Clark)")
      .def_readonly("vertex_attributes", &SubdivisionResult::vertex_attributes,
                    "#V' by k interpolated attributes (empty if none were given)")
      .def_readonly("labels", &SubdivisionResult::labels,
                    "#V' labels: common label of the parent edge, else the smaller; smallest of "
                    "the parent face's corners for a face vertex (empty if none)")
      .def_readonly("parents", &SubdivisionResult::parents,
                    "#V' by 2 parent-edge endpoints in the previous level ((v, v) for originals, "
                    "(-1, -1) for Catmull-Clark face vertices)")
      .def_readonly("parent_face", &SubdivisionResult::parent_face,
                    "#V' parent face of a Catmull-Clark face vertex in the previous level, -1 "
                    "for every other vertex");

  m.def(
      "loop_subdivide",
      [](const Mesh& mesh, int levels, std::optional<Eigen::MatrixXd> vertex_attributes,
         std::optional<Eigen::VectorXi> labels) {
        SubdivideOptions options;
        options.levels = levels;
        return loop_subdivide(mesh, options, vertex_attributes.value_or(Eigen::MatrixXd()),
                              labels.value_or(Eigen::VectorXi()));
      },
      py::arg("mesh"), py::arg("levels") = 1, py::arg("vertex_attributes") = py::none(),
      py::arg("labels") = py::none(), py::call_guard<py::gil_scoped_release>(),
      "Loop subdivision (OpenMesh) of a manifold triangle mesh, `levels` times in [0, 5].\n"
      "Keeps vertex order (originals first), carries per-corner UVs with sharp seams,\n"
      "interpolates colours and vertex_attributes (#V by k), propagates labels (#V).\n"
      "Raises InvalidInput for quads, non-manifold meshes, bad shapes or levels.");

  m.def(
      "catmull_clark_subdivide",
      [](const Mesh& mesh, int levels, std::optional<Eigen::MatrixXd> vertex_attributes,
         std::optional<Eigen::VectorXi> labels) {
        SubdivideOptions options;
        options.levels = levels;
        py::gil_scoped_release release;
        return catmull_clark_subdivide(mesh, options, vertex_attributes.value_or(Eigen::MatrixXd()),
                                       labels.value_or(Eigen::VectorXi()));
      },
      py::arg("mesh"), py::arg("levels") = 1, py::arg("vertex_attributes") = py::none(),
      py::arg("labels") = py::none(),
      "Catmull-Clark subdivision (OpenMesh) of a manifold triangle, quad or mixed mesh,\n"
      "`levels` times in [0, 5]; the result is all quads (V' = V + E + F per level).\n"
      "Vertices: originals in order, then one per edge (first appearance in F), then one per\n"
      "face. Carries per-corner UVs with sharp seams, interpolates colours and\n"
      "vertex_attributes (#V by k), propagates labels (#V). Raises InvalidInput for\n"
      "non-manifold meshes, degenerate faces, bad shapes or levels.");

  m.def(
      "subdivide",
      [](const Mesh& mesh, int levels, const std::string& scheme,
         std::optional<Eigen::MatrixXd> vertex_attributes, std::optional<Eigen::VectorXi> labels) {
        SubdivideOptions options;
        options.levels = levels;
        if (scheme == "auto") {
          options.scheme = SubdivisionScheme::automatic;
        } else if (scheme == "loop") {
          options.scheme = SubdivisionScheme::loop;
        } else if (scheme == "catmull_clark") {
          options.scheme = SubdivisionScheme::catmull_clark;
        } else {
          throw InvalidInput("subdivide: scheme must be 'auto', 'loop' or 'catmull_clark', got '" +
                             scheme + "'");
        }
        py::gil_scoped_release release;
        return subdivide(mesh, options, vertex_attributes.value_or(Eigen::MatrixXd()),
                         labels.value_or(Eigen::VectorXi()));
      },
      py::arg("mesh"), py::arg("levels") = 1, py::arg("scheme") = "auto",
      py::arg("vertex_attributes") = py::none(), py::arg("labels") = py::none(),
      "Subdivide `levels` times by scheme 'loop', 'catmull_clark' or 'auto' (Catmull-Clark if\n"
      "the mesh has any quad, Loop otherwise). Returns a SubdivisionResult; raises\n"
      "InvalidInput as the chosen scheme does, or for an unknown scheme.");
}
