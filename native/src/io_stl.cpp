// STL: binary (told by its size, 84 + 50 * #triangles) or ASCII; corners are merged into
// indexed vertices. Written binary, float32.
#include "io_formats.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io_text.h"

namespace head_recon::io_detail {

namespace {

// Turns 3 positions per triangle into an indexed mesh: exactly equal positions become one
// vertex, numbered in order of first occurrence (an open-addressing hash of positions).
void index_stl(const std::vector<double>& corners, bool merge, Soup& soup) {
  const size_t n = corners.size() / 3;
  if (!merge) {
    soup.positions = corners;
    for (size_t t = 0; t < n / 3; ++t) {
      const int base = static_cast<int>(3 * t);
      soup.faces.insert(soup.faces.end(), {base, base + 1, base + 2, -1});
    }
    return;
  }
  size_t capacity = 16;
  while (capacity < 2 * n) capacity *= 2;
  std::vector<int> slots(capacity, -1);
  auto hash = [](const double* p) {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int k = 0; k < 3; ++k) {
      std::uint64_t bits = 0;
      const double x = p[k] + 0.0;  // -0.0 and 0.0 are equal positions
      std::memcpy(&bits, &x, sizeof(bits));
      h ^= bits + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
      h *= 0xff51afd7ed558ccdull;
      h ^= h >> 33;
    }
    return h;
  };
  soup.positions.reserve(corners.size() / 4);
  soup.faces.reserve(4 * (n / 3));
  for (size_t c = 0; c < n; ++c) {
    const double* p = &corners[3 * c];
    size_t slot = static_cast<size_t>(hash(p)) & (capacity - 1);
    int vertex = -1;
    while (slots[slot] >= 0) {
      const double* q = &soup.positions[3 * static_cast<size_t>(slots[slot])];
      if (p[0] == q[0] && p[1] == q[1] && p[2] == q[2]) {
        vertex = slots[slot];
        break;
      }
      slot = (slot + 1) & (capacity - 1);
    }
    if (vertex < 0) {
      vertex = static_cast<int>(soup.vertex_count());
      slots[slot] = vertex;
      soup.positions.insert(soup.positions.end(), p, p + 3);
    }
    soup.faces.push_back(vertex);
    if (c % 3 == 2) soup.faces.push_back(-1);
  }
}

}  // namespace

Soup read_stl(const std::string& file, std::string_view data, const LoadOptions& options) {
  if (data.empty()) fail(file, "no triangles (empty input)");
  std::vector<double> corners;
  bool binary = false;
  if (data.size() >= 84) {
    const auto count = load_raw<std::uint32_t>(data.data() + 80, !host_is_little_endian());
    binary = 84 + 50 * static_cast<std::uint64_t>(count) == data.size();
  }
  const size_t first = data.find_first_not_of(" \t\r\n");
  const bool solid = first != std::string_view::npos && data.substr(first, 5) == "solid";
  if (binary) {
    const auto count = load_raw<std::uint32_t>(data.data() + 80, !host_is_little_endian());
    if (count == 0) fail(file, "no triangles");
    corners.resize(9 * static_cast<size_t>(count));
    const bool swap = !host_is_little_endian();
    for (size_t t = 0; t < count; ++t) {
      const char* record = data.data() + 84 + 50 * t + 12;  // skip the facet normal
      for (size_t k = 0; k < 9; ++k) {
        const double x = load_raw<float>(record + 4 * k, swap);
        if (!std::isfinite(x)) {
          fail(file, "triangle " + std::to_string(t) + " has a non-finite coordinate (" +
                         describe_non_finite(x) + ")");
        }
        corners[9 * t + k] = x;
      }
    }
  } else if (solid) {
    LineCursor lines(data);
    std::string_view line;
    std::vector<std::string_view> tokens;
    std::vector<double> loop;
    bool in_loop = false;
    while (lines.next(line)) {
      split(line, tokens);
      if (tokens.empty()) continue;
      const long n = lines.line_number();
      const std::string_view key = tokens[0];
      if (key == "solid" || key == "endsolid" || key == "endfacet") continue;
      if (key == "facet") {
        if (tokens.size() != 5 || tokens[1] != "normal")
          fail_line(file, n, "expected 'facet normal nx ny nz'");
        for (size_t k = 2; k < 5; ++k) number_at(tokens[k], file, n);
      } else if (key == "outer") {
        if (tokens.size() != 2 || tokens[1] != "loop") fail_line(file, n, "expected 'outer loop'");
        in_loop = true;
        loop.clear();
      } else if (key == "vertex") {
        if (!in_loop) fail_line(file, n, "vertex outside 'outer loop'");
        if (tokens.size() != 4) fail_line(file, n, "vertex needs 3 coordinates");
        for (size_t k = 1; k < 4; ++k) {
          const double x = number_at(tokens[k], file, n);
          if (!std::isfinite(x))
            fail_line(file, n,
                      "vertex has a non-finite coordinate (" + describe_non_finite(x) + ")");
          loop.push_back(x);
        }
      } else if (key == "endloop") {
        if (!in_loop) fail_line(file, n, "'endloop' without 'outer loop'");
        in_loop = false;
        const size_t count = loop.size() / 3;
        if (count < 3) {
          fail_line(file, n, "facet has " + std::to_string(count) + " vertices (needs at least 3)");
        }
        for (size_t k = 1; k + 1 < count; ++k) {
          for (size_t c : {size_t{0}, k, k + 1})
            corners.insert(corners.end(), &loop[3 * c], &loop[3 * c] + 3);
        }
      } else {
        fail_line(file, n, "unexpected " + quoted(key) + " in ASCII STL");
      }
    }
    if (in_loop) fail(file, "file ends inside a facet (truncated?)");
    if (corners.empty()) fail(file, "no triangles");
  } else if (data.size() >= 84) {
    const auto count = load_raw<std::uint32_t>(data.data() + 80, !host_is_little_endian());
    fail(file, "binary STL header says " + std::to_string(count) + " triangles (" +
                   std::to_string(84 + 50 * static_cast<std::uint64_t>(count)) +
                   " bytes), but the file has " + std::to_string(data.size()) +
                   " bytes (truncated?)");
  } else {
    fail(file, "not an STL file (too short for binary STL and no 'solid' header)");
  }
  Soup soup;
  index_stl(corners, options.merge_stl_vertices, soup);
  return soup;
}

std::string write_stl(const std::string& path, const Mesh& mesh, const SaveOptions& /*options*/) {
  if (mesh.is_point_cloud())
    fail(path, "cannot write a point cloud as STL (STL holds triangles only)");
  const Eigen::MatrixXi T = triangulate(mesh.F);
  std::string out(80, ' ');
  const std::string title = "binary STL written by head_recon";
  out.replace(0, title.size(), title);
  out.reserve(84 + 50 * static_cast<size_t>(T.rows()));
  put(out, static_cast<std::uint32_t>(T.rows()));
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d a = mesh.V.row(T(t, 0)), b = mesh.V.row(T(t, 1)), c = mesh.V.row(T(t, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    for (int k = 0; k < 3; ++k) put(out, static_cast<float>(n[k]));
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      for (int k = 0; k < 3; ++k) put(out, static_cast<float>((*p)[k]));
    }
    put(out, std::uint16_t{0});
  }
  return out;
}

}  // namespace head_recon::io_detail
