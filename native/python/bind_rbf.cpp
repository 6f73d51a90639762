// Python bindings of the RBF stage: RbfOptions, RbfDeformer, deform_by_regions,
// regions_from_polygons.
#include "bindings.h"
#include "head_recon/rbf.h"

HEAD_RECON_BINDINGS(rbf) {
  namespace py = pybind11;
  using namespace head_recon;
  using Release = py::call_guard<py::gil_scoped_release>;

  py::class_<RbfOptions>(m, "RbfOptions", "Options of the shifted-log RBF deformation.")
      .def(py::init<>())
      .def(py::init([](double k2, double regularization) {
             RbfOptions options;
             options.k2 = k2;
             options.regularization = regularization;
             return options;
           }),
           py::arg("k2") = 1.0, py::arg("regularization") = 0.0)
      .def_readwrite("k2", &RbfOptions::k2,
                     "kernel shift k^2 of sqrt(log(r^2 + k^2)), >= 1, in normalised units")
      .def_readwrite("regularization", &RbfOptions::regularization,
                     "added to the kernel diagonal; 0 interpolates exactly");

  py::class_<RbfDeformer>(m, "RbfDeformer",
                          "Displacement field sqrt(log(r^2 + k^2)) RBF + linear polynomial,\n"
                          "fitted once to displacements at centres and evaluated many times.")
      .def(py::init<>())
      .def("fit", &RbfDeformer::fit, py::arg("centres"), py::arg("displacements"),
           py::arg("options") = RbfOptions{}, Release(),
           "Fit to #M by 3 centres and their #M by 3 displacements. Raises InvalidInput for\n"
           "fewer than 4 centres, mismatched shapes, NaN/Inf, coinciding or coplanar centres;\n"
           "SolverError if the system is numerically singular.")
      .def("evaluate", &RbfDeformer::evaluate, py::arg("points"), Release(),
           "Displacements (#P by 3) at #P by 3 points.")
      .def_property_readonly("fitted", &RbfDeformer::fitted)
      .def_property_readonly("kernel_weights", &RbfDeformer::kernel_weights,
                             "#M by 3 kernel weights")
      .def_property_readonly("polynomial_weights", &RbfDeformer::polynomial_weights,
                             "4 by 3 (c0, c1, c2, c3) on normalised coordinates")
      .def_property_readonly("centres", &RbfDeformer::centres, "#M by 3 centres")
      .def_property_readonly("centroid", &RbfDeformer::centroid,
                             "normalisation centre (the centres' mean)")
      .def_property_readonly("scale", &RbfDeformer::scale,
                             "normalisation scale (the centres' RMS radius)");

  m.attr("REGION_LOWER_LIP") = static_cast<int>(kLowerLip);
  m.attr("REGION_UPPER_LIP") = static_cast<int>(kUpperLip);
  m.attr("REGION_ELSEWHERE") = static_cast<int>(kElsewhere);

  m.def("deform_by_regions", &deform_by_regions, py::arg("vertices"), py::arg("vertex_region"),
        py::arg("centres"), py::arg("displacements"), py::arg("centre_region"),
        py::arg("options") = RbfOptions{}, Release(),
        "Region-aware RBF deformation of #V by 3 vertices (regions 0 lower lip, 1 upper lip,\n"
        "2 elsewhere): lower-lip vertices follow every centre but the upper lip's, upper-lip\n"
        "vertices every centre but the lower lip's, the rest all centres. Returns #V by 3.");
  m.def("regions_from_polygons", &regions_from_polygons, py::arg("points"),
        py::arg("lower_polygon"), py::arg("upper_polygon"), Release(),
        "Region labels (0 lower lip, 1 upper lip, 2 elsewhere) of #P by 3 points by\n"
        "point-in-polygon in cylindrical coordinates u = atan2(x, z), v = y.");
}
