#pragma once
// Mesh and point-cloud files: OBJ, PLY, STL, OFF and XYZ, read strictly (every problem is
// an InvalidInput naming the file) and written losslessly for text formats.

#include <string>
#include <string_view>

#include "head_recon/mesh.h"

namespace head_recon {

/// Options of load_mesh.
struct LoadOptions {
  /// STL stores three positions per triangle; merge exactly equal positions into one
  /// vertex so the result is an indexed mesh (vertices in order of first occurrence).
  bool merge_stl_vertices = true;
  /// Keep normals and colours found in the file (N, C); false leaves them empty.
  bool read_attributes = true;
};

/// Options of save_mesh.
struct SaveOptions {
  /// PLY only: binary little-endian (true) or ASCII (false).
  bool binary = true;
  /// Binary PLY only: float32 positions, normals and texture coordinates instead of
  /// float64. (Binary STL is always float32.)
  bool single_precision = false;
};

/// Reads a mesh or point cloud; the format follows the extension (case-insensitive):
/// - .obj: v (optionally followed by r g b), vn, vt, f with v, v/vt, v//vn, v/vt/vn and
///   negative (relative) indices. UV/FUV hold the per-corner texture coordinates when
///   every face has them; N is filled when every vertex has exactly one normal index (or,
///   for a point cloud, when there are as many vn as v).
/// - .ply: ascii, binary_little_endian, binary_big_endian; vertex x y z (any numeric
///   type), optional nx ny nz and red green blue (uchar scaled to [0, 1], float as is);
///   face list `vertex_indices` or `vertex_index`; other properties and elements skipped.
/// - .stl: ASCII or binary (binary when the size is 84 + 50 * #triangles).
/// - .off: OFF with optional C/N/ST prefixes (COFF, NOFF, CNOFF, STOFF); integer colours
///   are scaled from [0, 255].
/// - .xyz: one point a line, 3 columns (x y z), 6 (x y z and nx ny nz when every row's
///   last three are unit vectors, else r g b) or 9 (x y z nx ny nz r g b); colours above 1
///   are scaled from [0, 255]; '#' starts a comment; commas also separate values.
/// Triangles and quads are kept as they are (F is #F by 3 if all faces are triangles,
/// else #F by 4 with -1 padding triangles); larger polygons are fan-triangulated. A file
/// with vertices but no faces gives a point cloud (F is 0 by 3).
/// Throws InvalidInput, with one line naming the file and the problem, for a missing or
/// unreadable file, an unsupported extension, empty input, malformed or non-finite
/// numbers, out-of-range face indices, faces with fewer than 3 corners, or truncated data.
Mesh load_mesh(const std::string& path, const LoadOptions& options = {});

/// Writes a mesh or point cloud; the format follows the extension (case-insensitive):
/// - .obj: v (with r g b when C is present), vt and per-corner indices when UVs are
///   present, vn (one per vertex) when N is present.
/// - .ply: binary little-endian or ASCII (options.binary); float64 positions unless
///   options.single_precision; normals as nx ny nz; colours as uchar red green blue
///   (8 bits per channel); a point cloud has no face element.
/// - .off: OFF, NOFF, COFF or CNOFF depending on normals and colours.
/// - .stl: binary, float32; quads are split into two triangles. Not for point clouds.
/// - .xyz: x y z per point, plus nx ny nz when N is present.
/// Texture coordinates are written to OBJ only. Text is written with the shortest
/// representation that reads back to the same double, so a text round trip is exact.
/// Throws InvalidInput (naming the path) for an invalid mesh (see validate_mesh),
/// attribute matrices of the wrong shape, an unsupported extension, a point cloud saved
/// as STL, or a path that cannot be written.
void save_mesh(const std::string& path, const Mesh& mesh, const SaveOptions& options = {});

/// Writes `data` to `path` so that a failure never leaves a partial file: the bytes go to a
/// temporary file in the same folder (".<name>.tmp-<pid>-<n>"), every write is checked,
/// the file is fsynced and renamed over `path` (atomic on one file system), then the folder
/// is fsynced. An existing file keeps its permissions; a symbolic link's target is replaced.
/// On any failure the temporary file is removed and `path` keeps its previous content.
/// Every output of the project (meshes, reports, landmark files) is written with it.
/// Throws InvalidInput "<path>: cannot write the file: <what> (<reason>)" for a path that is
/// a folder or not a regular file, a missing folder, a folder that cannot be written, a
/// full disk, a file size limit, or any failed write, flush or rename.
void write_file_atomically(const std::string& path, std::string_view data);

/// Checks, before any long work, that write_file_atomically(path, ...) can succeed as far as
/// can be known: the folder exists and a file can be created in it, and path is not a
/// folder or another non-regular file. Throws InvalidInput as write_file_atomically does.
void check_writable(const std::string& path);

}  // namespace head_recon
