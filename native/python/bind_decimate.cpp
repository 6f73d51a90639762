// Python bindings of the decimation stage: DecimateResult, decimate, triangle_count.
#include "bindings.h"
#include "head_recon/decimate.h"

HEAD_RECON_BINDINGS(decimate, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  Struct<DecimateResult>(m, "DecimateResult", "Result of decimate.")
      .field("mesh", &DecimateResult::mesh, "V and F (#F by 3) only: normals, colours and UVs are not carried")
      .field("triangles_before", &DecimateResult::triangles_before, "the input's triangles (a quad counts two)")
      .field("cell", &DecimateResult::cell, "the grid's cell edge, in the mesh's units");

  m.def("decimate", &decimate, py::arg("mesh"), py::arg("target_triangles"), Release(),
        "Decimates a mesh by vertex clustering to about target_triangles triangles (within some\n"
        "15 %): one vertex per piece of surface in each grid cell, placed by the cell's plane\n"
        "quadric; turned-over and duplicate triangles dropped. Returns a DecimateResult. Raises\n"
        "InvalidInput for an invalid mesh, a point cloud, no area, or a target below 100.");
  m.def("triangle_count", [](const Mesh& mesh) { return triangle_count(mesh.F); }, py::arg("mesh"),
        "The triangles of the mesh's faces split into fans (a quad counts two).");
}
