// Python bindings of the subdivision stage: SubdivisionScheme, SubdivideOptions,
// SubdivisionResult, loop_subdivide, catmull_clark_subdivide and subdivide.
#include <optional>

#include "bindings.h"
#include "head_recon/subdivision.h"

namespace {

using namespace head_recon;
using Subdivider = SubdivisionResult (*)(const Mesh&, const SubdivideOptions&,
                                         const Eigen::MatrixXd&, const Eigen::VectorXi&);

/// The binding of one subdivider: vertex_attributes and labels are None or arrays.
auto optional_attributes(Subdivider subdivider) {
  return [subdivider](const Mesh& mesh, const SubdivideOptions& options,
                      const std::optional<Eigen::MatrixXd>& vertex_attributes,
                      const std::optional<Eigen::VectorXi>& labels) {
    return subdivider(mesh, options, vertex_attributes.value_or(Eigen::MatrixXd()),
                      labels.value_or(Eigen::VectorXi()));
  };
}

}  // namespace

HEAD_RECON_BINDINGS(subdivision, 0) {
  namespace py = pybind11;
  using python::Struct;

  py::enum_<SubdivisionScheme>(m, "SubdivisionScheme",
                               "Which subdivision scheme subdivide() applies.")
      .value("automatic", SubdivisionScheme::automatic,
             "Catmull-Clark if the mesh has at least one quad, Loop otherwise")
      .value("loop", SubdivisionScheme::loop, "Loop (triangle meshes only)")
      .value("catmull_clark", SubdivisionScheme::catmull_clark,
             "Catmull-Clark (triangles, quads or both)");

  Struct<SubdivideOptions>(m, "SubdivideOptions", "Options of the subdivision functions.")
      .field("levels", &SubdivideOptions::levels,
             "Number of subdivision steps in [0, 5]; each multiplies the face count by 4 (the "
             "first Catmull-Clark step turns every n-gon into n quads).")
      .field("scheme", &SubdivideOptions::scheme,
             "Read by subdivide() only; loop_subdivide and catmull_clark_subdivide ignore it.");

  Struct<SubdivisionResult>(m, "SubdivisionResult",
                            "Result of loop_subdivide, catmull_clark_subdivide and subdivide.")
      .field("mesh", &SubdivisionResult::mesh,
             "The subdivided mesh: #F' by 3 triangles (Loop) or #F' by 4 quads (Catmull-Clark; "
             "with levels 0 the input's faces unchanged). Vertices 0..#V-1 are the input's, in "
             "order, at their smoothed positions; UV/FUV are carried if the input had them, N "
             "is recomputed if the input had normals, C is interpolated like vertex_attributes.")
      .field("vertex_attributes", &SubdivisionResult::vertex_attributes,
             "#V' by k: the input's rows for original vertices, the mean of the parent edge's "
             "two endpoints for each edge vertex and the mean of the parent face's corners for "
             "each Catmull-Clark face vertex (applied per level). Empty if none were given.")
      .field("labels", &SubdivisionResult::labels,
             "#V': an original vertex keeps its label; an edge vertex takes its parent edge's "
             "label if both endpoints agree, otherwise the smaller of the two; a Catmull-Clark "
             "face vertex takes the smallest label of its parent face's corners. Empty if none "
             "were given.")
      .field("parents", &SubdivisionResult::parents,
             "#V' by 2 vertex indices of the previous level: the parent edge's endpoints "
             "(smaller first) of an edge vertex, (v, v) for an original vertex v and (-1, -1) "
             "for a Catmull-Clark face vertex.")
      .field("parent_face", &SubdivisionResult::parent_face,
             "#V': the previous level's face a Catmull-Clark face vertex was created in, -1 for "
             "every other vertex (always -1 after Loop subdivision).");

  using python::Release;
  const py::arg mesh_a("mesh");
  const py::arg_v options_a = python::options_arg<SubdivideOptions>();
  const py::arg_v attributes_a = py::arg("vertex_attributes") = py::none();
  const py::arg_v labels_a = py::arg("labels") = py::none();
  m.def("loop_subdivide", optional_attributes(&loop_subdivide), mesh_a, options_a, attributes_a,
        labels_a, Release(),
        "Loop subdivision (OpenMesh) of a manifold triangle mesh, options.levels times; returns\n"
        "a SubdivisionResult. Each level adds one vertex per edge and splits every triangle into\n"
        "four; per-corner UVs keep their seams; vertex_attributes (#V by k) are interpolated and\n"
        "labels (#V) propagated. Raises InvalidInput for an invalid mesh, no faces, a quad, a\n"
        "repeated vertex, a non-manifold edge or vertex, attributes of the wrong shape or\n"
        "levels outside [0, 5]; SolverError if the result lacks Loop's structure.");
  m.def("catmull_clark_subdivide", optional_attributes(&catmull_clark_subdivide), mesh_a,
        options_a, attributes_a, labels_a, Release(),
        "Catmull-Clark subdivision (OpenMesh) of a manifold triangle, quad or mixed mesh,\n"
        "options.levels times; returns a SubdivisionResult. Each level adds one vertex per edge\n"
        "and one per face and splits every n-gon into n quads. Vertices: the previous level's,\n"
        "then one per edge (first appearance walking the faces), then one per face. UVs keep\n"
        "their seams; vertex_attributes (#V by k) are interpolated and labels (#V) propagated.\n"
        "Raises InvalidInput as loop_subdivide does (quads allowed); SolverError if OpenMesh's\n"
        "output lacks Catmull-Clark's structure.");
  m.def("subdivide", optional_attributes(&subdivide), mesh_a, options_a, attributes_a, labels_a,
        Release(),
        "Subdivides by options.scheme: catmull_clark_subdivide, loop_subdivide, or (automatic)\n"
        "Catmull-Clark when any face of the mesh is a quad and Loop otherwise. Returns a\n"
        "SubdivisionResult; raises what the chosen function raises.");
}
