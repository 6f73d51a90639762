// Python bindings of the RBF stage: RbfOptions, RbfDeformer, deform_by_regions,
// regions_from_polygons.
#include "bindings.h"
#include "head_recon/rbf.h"

HEAD_RECON_BINDINGS(rbf, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Release;

  python::Struct<RbfOptions>(m, "RbfOptions", "Options of the shifted-log RBF deformation.")
      .field("k2", &RbfOptions::k2,
             "Kernel shift k^2 of g(r) = sqrt(log(r^2 + k^2)) (thesis eq. 3.7); must be >= 1 so "
             "the logarithm is never negative. r is measured in normalised units; a larger "
             "shift flattens the kernel and worsens the conditioning of the system, so keep it "
             "near 1.")
      .field("regularization", &RbfOptions::regularization,
             "Added to the diagonal of the kernel block of the system; 0 interpolates the "
             "displacements exactly at the centres, > 0 approximates them (smoother field).");

  py::class_<RbfDeformer>(m, "RbfDeformer",
                          "Displacement field sqrt(log(r^2 + k^2)) RBF + linear polynomial,\n"
                          "fitted once to displacements at centres and evaluated many times.")
      .def(py::init<>())
      .def("fit", &RbfDeformer::fit, py::arg("centres"), py::arg("displacements"),
           python::options_arg<RbfOptions>(), Release(),
           "Fits the field to #M by 3 centres and their #M by 3 displacements. Raises\n"
           "InvalidInput if #M < 4, the shapes differ, either holds NaN/Inf, two centres\n"
           "coincide, the centres are coplanar or collinear, or the options are out of range;\n"
           "SolverError if the system cannot be solved accurately. On a raise the deformer\n"
           "keeps its previous fit.")
      .def("evaluate", &RbfDeformer::evaluate, py::arg("points"), Release(),
           "Displacements (#P by 3) of #P by 3 points. Raises InvalidInput if the deformer is\n"
           "not fitted, or points is not #P by 3 or holds NaN/Inf.")
      .def_property_readonly("fitted", &RbfDeformer::fitted)
      .def_property_readonly("kernel_weights", &RbfDeformer::kernel_weights,
                             "#M by 3: kernel weights a_i per output coordinate")
      .def_property_readonly("polynomial_weights", &RbfDeformer::polynomial_weights,
                             "4 by 3: (c0, c1, c2, c3) per output coordinate, on normalised "
                             "coordinates")
      .def_property_readonly("centres", &RbfDeformer::centres,
                             "#M by 3: the centres as given to fit (original units)")
      .def_property_readonly("centroid", &RbfDeformer::centroid,
                             "normalisation x' = (x - centroid) / scale: the centres' mean")
      .def_property_readonly("scale", &RbfDeformer::scale,
                             "normalisation scale: the centres' RMS distance from the centroid")
      .def_property_readonly("options", &RbfDeformer::options, "the RbfOptions of the fit");

  m.attr("REGION_LOWER_LIP") = static_cast<int>(kLowerLip);
  m.attr("REGION_UPPER_LIP") = static_cast<int>(kUpperLip);
  m.attr("REGION_ELSEWHERE") = static_cast<int>(kElsewhere);
  m.attr("REGION_LOWER_LID") = static_cast<int>(kLowerLid);
  m.attr("REGION_UPPER_LID") = static_cast<int>(kUpperLid);

  m.def("deform_by_regions", &deform_by_regions, py::arg("vertices"), py::arg("vertex_region"),
        py::arg("centres"), py::arg("displacements"), py::arg("centre_region"),
        python::options_arg<RbfOptions>(), Release(),
        "Region-aware RBF deformation (thesis 3.6.4) of #V by 3 vertices (vertex_region #V in\n"
        "0 lower lip, 1 upper lip, 2 elsewhere, 3 lower lid, 4 upper lid) by displacements at\n"
        "#M by 3 centres (centre_region #M): lower-lip vertices follow every centre but the\n"
        "upper lip's, upper-lip vertices every centre but the lower lip's, each lid every\n"
        "centre but the other lid's, the rest all centres. Returns #V by 3. Raises\n"
        "InvalidInput for mismatched sizes, labels outside {0, ..., 4}, or a field whose\n"
        "centres RbfDeformer.fit rejects; SolverError as RbfDeformer.fit does.");
  m.def("regions_from_polygons", &regions_from_polygons, py::arg("points"),
        py::arg("lower_polygon"), py::arg("upper_polygon"), Release(),
        "Region labels (#P: 0 lower lip, 1 upper lip, 2 elsewhere) of #P by 3 points by\n"
        "point-in-polygon in cylindrical coordinates u = atan2(x, z), v = y; the polygons are\n"
        "#K by 3 points in 3D, closed implicitly. A point inside both is labelled lower lip.\n"
        "Raises InvalidInput if a polygon has fewer than 3 points, any input is not #n by 3\n"
        "or holds NaN/Inf, or a polygon winds around the axis.");
}
