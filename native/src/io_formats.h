#pragma once
// Internal to the mesh readers and writers: what every format reads into (a Soup, which
// io.cpp turns into a Mesh), byte order for the binary formats, and one reader and one
// writer per format (io_obj.cpp, io_ply.cpp, io_stl.cpp, io_off.cpp, io_xyz.cpp).
// A reader gets the file's whole content and the file name for its messages; it throws
// InvalidInput "<file>: ..." for anything it cannot read exactly. A writer gets a mesh that
// load/save checks already passed and returns the file's content.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "head_recon/io.h"
#include "head_recon/mesh.h"

namespace head_recon::io_detail {

/// Parsed geometry before it becomes a Mesh: flat row-major arrays, faces as 4 slots with
/// -1 padding triangles.
struct Soup {
  std::vector<double> positions;  // 3 per vertex
  std::vector<double> normals;    // 3 per vertex or empty
  std::vector<double> colors;     // 3 per vertex or empty
  std::vector<double> uvs;        // 2 per texture coordinate or empty
  std::vector<int> faces;         // 4 per face
  std::vector<int> face_uvs;      // 4 per face or empty

  size_t vertex_count() const { return positions.size() / 3; }
};

/// Appends a polygon of n >= 3 corners as a triangle or quad, or as a fan of triangles.
inline void add_polygon(std::vector<int>& faces, const int* corners, size_t n) {
  if (n <= 4) {
    for (size_t k = 0; k < 4; ++k) faces.push_back(k < n ? corners[k] : -1);
    return;
  }
  for (size_t k = 1; k + 1 < n; ++k) {
    faces.insert(faces.end(), {corners[0], corners[k], corners[k + 1], -1});
  }
}

// --- byte order -------------------------------------------------------------------------

inline bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

/// The T stored at p, byte-swapped when `swap`.
template <typename T>
T load_raw(const char* p, bool swap) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

/// Appends `value` little-endian.
template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (!host_is_little_endian()) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// --- one reader and one writer per format -------------------------------------------------
// Every reader has one signature and every writer another, so that io.cpp keeps them in one
// table; a format ignores the options that do not concern it.

Soup read_obj(const std::string& file, std::string_view text, const LoadOptions& options);
Soup read_ply(const std::string& file, std::string_view data, const LoadOptions& options);
/// Merges equal corners into vertices when options.merge_stl_vertices.
Soup read_stl(const std::string& file, std::string_view data, const LoadOptions& options);
Soup read_off(const std::string& file, std::string_view text, const LoadOptions& options);
Soup read_xyz(const std::string& file, std::string_view text, const LoadOptions& options);

std::string write_obj(const std::string& path, const Mesh& mesh, const SaveOptions& options);
/// Binary or ASCII, float32 or float64, per options.
std::string write_ply(const std::string& path, const Mesh& mesh, const SaveOptions& options);
/// Fails for a point cloud (STL holds triangles only).
std::string write_stl(const std::string& path, const Mesh& mesh, const SaveOptions& options);
std::string write_off(const std::string& path, const Mesh& mesh, const SaveOptions& options);
std::string write_xyz(const std::string& path, const Mesh& mesh, const SaveOptions& options);

}  // namespace head_recon::io_detail
