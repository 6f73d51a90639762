// The Python module `head_recon._native`: NumPy arrays and plain structs in and out.
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bindings.h"
#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/version.h"

namespace head_recon::python {

namespace {
struct Registered {
  int layer;
  std::string name;
  Binder bind;
};

std::vector<Registered>& registry() {
  static std::vector<Registered> binders;
  return binders;
}
}  // namespace

int add_binder(int layer, const char* name, Binder binder) {
  registry().push_back({layer, name, binder});
  return static_cast<int>(registry().size());
}

std::string short_repr(py::handle value) {
  constexpr py::ssize_t kShown = 6;
  if (py::isinstance<py::array>(value)) {
    const auto array = py::reinterpret_borrow<py::array>(value);
    if (array.ndim() == 1 && array.size() <= kShown) return py::repr(value);
    std::string shape;
    for (py::ssize_t d = 0; d < array.ndim(); ++d)
      shape += (d > 0 ? "x" : "") + std::to_string(array.shape(d));
    return "array(" + shape + " " + std::string(py::str(array.dtype())) + ")";
  }
  const bool sized = py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value) ||
                     py::isinstance<py::dict>(value);
  if (sized && py::len(value) > static_cast<size_t>(kShown))
    return (py::isinstance<py::dict>(value) ? "{" : "[") + std::to_string(py::len(value)) +
           " items" + (py::isinstance<py::dict>(value) ? "}" : "]");
  return py::repr(value);
}

std::string struct_repr(py::handle self, const std::vector<std::string>& fields) {
  std::string text = std::string(py::str(py::type::handle_of(self).attr("__name__"))) + "(";
  for (size_t i = 0; i < fields.size(); ++i) {
    text += (i > 0 ? ", " : "") + fields[i] + "=" + short_repr(self.attr(fields[i].c_str()));
  }
  return text + ")";
}

}  // namespace head_recon::python

PYBIND11_MODULE(_native, m) {
  namespace py = pybind11;
  using namespace head_recon;
  m.doc() = "head_recon native core: mesh I/O, registration, subdivision, scan queries, fitting";

  // InvalidInput -> head_recon._native.InvalidInput (a ValueError);
  // SolverError -> head_recon._native.SolverError (a RuntimeError).
  py::register_exception<InvalidInput>(m, "InvalidInput", PyExc_ValueError);
  py::register_exception<SolverError>(m, "SolverError", PyExc_RuntimeError);
  // Cancelled -> head_recon._native.Cancelled (an Exception): a progress callback stopped it.
  py::register_exception<Cancelled>(m, "Cancelled", PyExc_Exception);

  m.def("version", &version, "The native core's version string.");
  m.def("library_versions", &library_versions, "Versions of Eigen, OpenMesh, Embree and Open3D.");

  py::class_<Mesh>(m, "Mesh", "A triangle/quad mesh or a point cloud as NumPy arrays.")
      .def(py::init<>())
      .def(py::init([](Eigen::MatrixXd V, Eigen::MatrixXi F) {
             Mesh mesh;
             mesh.V = std::move(V);
             mesh.F = std::move(F);
             return mesh;
           }),
           py::arg("V"), py::arg("F") = Eigen::MatrixXi(0, 3))
      .def_readwrite("V", &Mesh::V, "#V by 3 float64 positions")
      .def_readwrite("F", &Mesh::F, "#F by 3 or 4 int32 indices (-1 pads triangles in quad meshes)")
      .def_readwrite("N", &Mesh::N, "#V by 3 normals or empty")
      .def_readwrite("C", &Mesh::C, "#V by 3 colours in [0, 1] or empty")
      .def_readwrite("UV", &Mesh::UV, "#T by 2 texture coordinates or empty")
      .def_readwrite("FUV", &Mesh::FUV, "per-corner indices into UV, shaped like F, or empty")
      .def_property_readonly("is_point_cloud", &Mesh::is_point_cloud)
      .def("validate", &validate_mesh, py::arg("what") = "mesh",
           "Raise InvalidInput if the mesh is empty, holds NaN/Inf or bad face indices.")
      .def("__repr__", [](const Mesh& mesh) {
        return "<head_recon.Mesh " + std::to_string(mesh.V.rows()) + " vertices, " +
               std::to_string(mesh.F.rows()) + " faces>";
      });
  m.def("triangulate", [](const Eigen::MatrixXi& F) { return triangulate(F); }, py::arg("F"),
        "Triangles (#T by 3) of a triangle or quad-dominant face matrix.");
  m.def("vertex_normals", &vertex_normals, py::arg("V"), py::arg("F"),
        "Area-weighted unit vertex normals (#V by 3).");

  auto binders = head_recon::python::registry();
  std::sort(binders.begin(), binders.end(), [](const auto& a, const auto& b) {
    return std::tie(a.layer, a.name) < std::tie(b.layer, b.name);
  });
  for (const auto& binder : binders) binder.bind(m);
}
