// Python bindings of mesh I/O and mesh topology: LoadOptions, SaveOptions, load_mesh,
// save_mesh, MeshInfo, mesh_info.
#include "bindings.h"
#include "head_recon/io.h"
#include "head_recon/mesh_info.h"

HEAD_RECON_BINDINGS(io, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Struct;
  using python::Release;

  Struct<LoadOptions>(m, "LoadOptions", "Options of load_mesh.")
      .field("merge_stl_vertices", &LoadOptions::merge_stl_vertices,
             "STL stores three positions per triangle; merge exactly equal positions into one "
             "vertex so the result is an indexed mesh (vertices in order of first occurrence).")
      .field("read_attributes", &LoadOptions::read_attributes,
             "Keep normals and colours found in the file (N, C); False leaves them empty.");

  Struct<SaveOptions>(m, "SaveOptions", "Options of save_mesh.")
      .field("binary", &SaveOptions::binary,
             "PLY only: binary little-endian (True) or ASCII (False).")
      .field("single_precision", &SaveOptions::single_precision,
             "Binary PLY only: float32 positions, normals and texture coordinates instead of "
             "float64. (Binary STL is always float32.)");

  m.def("load_mesh", &load_mesh, py::arg("path"), python::options_arg<LoadOptions>(), Release(),
        "Reads a mesh or point cloud from .obj, .ply (ASCII, binary LE/BE), .stl, .off or .xyz\n"
        "(by extension, case-insensitive). Triangles and quads are kept (F is #F by 3, or #F\n"
        "by 4 with -1 padding triangles; larger polygons are fan-triangulated); a file without\n"
        "faces gives a point cloud (F is 0 by 3). Raises InvalidInput (a ValueError), one line\n"
        "naming the file and the problem, for a missing or unreadable file, an unsupported\n"
        "extension, empty input, malformed or non-finite numbers, out-of-range face indices,\n"
        "faces with fewer than 3 corners, or truncated data.");

  m.def("save_mesh", &save_mesh, py::arg("path"), py::arg("mesh"),
        python::options_arg<SaveOptions>(), Release(),
        "Writes a mesh or point cloud as .obj, .ply (binary little-endian unless\n"
        "options.binary is False; float64 unless options.single_precision), .off, .stl\n"
        "(binary, float32) or .xyz. Text formats round-trip exactly. Raises InvalidInput\n"
        "(naming the path) for an invalid mesh, attribute matrices of the wrong shape, an\n"
        "unsupported extension, a point cloud saved as STL or a path that cannot be written.");

  Struct<MeshInfo>(m, "MeshInfo",
                   "Counts and topology of one mesh. Edges are unordered vertex pairs of "
                   "consecutive face corners (a quad has 4 edges, not its diagonal). The fields "
                   "are the keys of `head-recon info --json`.")
      .field("n_vertices", &MeshInfo::n_vertices, "vertices")
      .field("n_faces", &MeshInfo::n_faces, "triangles plus quads")
      .field("n_triangles", &MeshInfo::n_triangles, "triangles")
      .field("n_quads", &MeshInfo::n_quads, "quads")
      .field("n_edges", &MeshInfo::n_edges, "edges")
      .field("bbox_min", &MeshInfo::bbox_min, "corner of the axis-aligned box of V (3,)")
      .field("bbox_max", &MeshInfo::bbox_max, "the opposite corner (3,)")
      .field("boundary_edges", &MeshInfo::boundary_edges, "edges with exactly one face")
      .field("boundary_loops", &MeshInfo::boundary_loops,
             "connected components of the boundary edges")
      .field("non_manifold_edges", &MeshInfo::non_manifold_edges, "edges with more than two faces")
      .field("non_manifold_vertices", &MeshInfo::non_manifold_vertices,
             "Vertices whose faces do not form one fan: pinch (\"bow-tie\") vertices and vertices "
             "of non-manifold edges.")
      .field("isolated_vertices", &MeshInfo::isolated_vertices,
             "vertices no face uses (all of a point cloud)")
      .field("degenerate_faces", &MeshInfo::degenerate_faces, "faces that repeat a vertex")
      .field("components", &MeshInfo::components, "connected components of the faces")
      .field("euler_characteristic", &MeshInfo::euler_characteristic,
             "#V - #E + #F (2 for a closed sphere)")
      .field("is_point_cloud", &MeshInfo::is_point_cloud, "no faces");

  m.def("mesh_info", &mesh_info, py::arg("mesh"), Release(),
        "Counts vertices, faces, edges, boundaries, non-manifold elements and components of a\n"
        "triangle or quad-dominant mesh or of a point cloud. Returns a MeshInfo. Raises\n"
        "InvalidInput if the mesh is invalid (see Mesh.validate).");
}
