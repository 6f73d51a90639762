// Python bindings of the subdivision stage: loop_subdivide.
#include <optional>

#include "bindings.h"
#include "head_recon/subdivision.h"

HEAD_RECON_BINDINGS(subdivision) {
  namespace py = pybind11;
  using namespace head_recon;

  py::class_<SubdivisionResult>(m, "SubdivisionResult", "Result of loop_subdivide.")
      .def_readonly("mesh", &SubdivisionResult::mesh, "the subdivided triangle Mesh")
      .def_readonly("vertex_attributes", &SubdivisionResult::vertex_attributes,
                    "#V' by k interpolated attributes (empty if none were given)")
      .def_readonly("labels", &SubdivisionResult::labels,
                    "#V' labels: common label of the parent edge, else the smaller (empty if none)")
      .def_readonly("parents", &SubdivisionResult::parents,
                    "#V' by 2 parent-edge endpoints in the previous level ((v, v) for originals)");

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
}
