// Wavefront OBJ: v (optionally with r g b), vn, vt and f in every index form, read
// strictly in file order; written with v, vt, vn and per-corner indices.
#include "io_formats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io_text.h"

namespace head_recon::io_detail {

namespace {

// Resolves one OBJ index (1-based, or negative = relative to the `count` defined so far)
// to 0-based; positive indices are range-checked once the whole file is read.
int obj_index(std::string_view token, size_t count, const char* what, const std::string& file,
              long line) {
  const long long i = integer_at(token, file, line);
  if (i == 0)
    fail_line(file, line, std::string("face refers to ") + what + " 0 (OBJ indices start at 1)");
  if (i < 0) {
    const long long resolved = static_cast<long long>(count) + i;
    if (resolved < 0) {
      fail_line(file, line,
                std::string("face refers to ") + what + " " + std::to_string(i) + ", but only " +
                    std::to_string(count) + " precede it");
    }
    return static_cast<int>(resolved);
  }
  if (i > std::numeric_limits<int>::max()) {
    fail_line(
        file, line,
        std::string("face refers to ") + what + " " + std::to_string(i) + ", which is too large");
  }
  return static_cast<int>(i - 1);
}

void check_obj_range(const std::vector<int>& indices, const std::vector<long>& face_lines,
                     size_t count, const char* what, const char* plural, const std::string& file) {
  for (size_t c = 0; c < indices.size(); ++c) {
    const int i = indices[c];
    if (i >= static_cast<long long>(count)) {
      fail_line(file, face_lines[c / 4],
                std::string("face refers to ") + what + " " + std::to_string(i + 1) +
                    ", but the file has " + std::to_string(count) + " " + plural);
    }
  }
}

// Statements that carry nothing a Mesh holds: grouping, smoothing, materials, display
// attributes, lines and points (not surface), parameter-space vertices.
bool ignorable_obj_statement(std::string_view key) {
  static const char* const kIgnored[] = {"g",      "o",         "s",        "mg",       "mtllib",
                                         "usemtl", "maplib",    "usemap",   "lod",      "bevel",
                                         "c_interp", "d_interp", "shadow_obj", "trace_obj", "l",
                                         "p",      "vp"};
  for (const char* k : kIgnored) {
    if (key == k) return true;
  }
  return false;
}

// Free-form geometry statements: a surface the reader cannot turn into polygons.
bool free_form_obj_statement(std::string_view key) {
  static const char* const kFreeForm[] = {"cstype", "deg",  "bmat", "step", "curv", "curv2",
                                          "surf",   "parm", "trim", "hole", "scrv", "sp",
                                          "end",    "con",  "ctech", "stech"};
  for (const char* k : kFreeForm) {
    if (key == k) return true;
  }
  return false;
}

}  // namespace

Soup read_obj(const std::string& file, std::string_view text, const LoadOptions& /*options*/) {
  // Zero bytes after the last statement are padding some writers leave (Lee Perry-Smith's
  // scanned head ends in one): the text ends there. A zero byte anywhere before stays an
  // unknown statement.
  while (!text.empty() && (text.back() == '\0' || text.back() == '\n' || text.back() == '\r' ||
                           text.back() == ' ' || text.back() == '\t'))
    text.remove_suffix(1);
  Soup soup;
  std::vector<double> normals;    // every vn, 3 each
  std::vector<int> face_normals;  // 4 per face (normal indices), while every corner has one
  std::vector<long> face_lines;   // source line of every face, for messages
  bool all_colored = true, every_corner_uv = true, every_corner_normal = true;
  std::vector<std::string_view> tokens;
  std::vector<int> corners, corner_uvs, corner_normals;
  LineCursor lines(text);
  std::string_view line;
  while (lines.next(line)) {
    split(strip_comment(line), tokens);
    if (tokens.empty()) continue;
    const long n = lines.line_number();
    const std::string_view key = tokens[0];
    const size_t values = tokens.size() - 1;
    if (key == "v") {
      if (values != 3 && values != 4 && values != 6) {
        fail_line(file, n,
                  "vertex has " + std::to_string(values) +
                      " values (expected x y z, x y z w or x y z r g b)");
      }
      for (size_t k = 1; k <= 3; ++k) {
        const double x = number_at(tokens[k], file, n);
        if (!std::isfinite(x)) {
          fail_line(file, n,
                    "vertex " + std::to_string(soup.vertex_count() + 1) +
                        " has a non-finite coordinate (" + describe_non_finite(x) + ")");
        }
        soup.positions.push_back(x);
      }
      if (values == 6) {
        for (size_t k = 4; k <= 6; ++k) {
          const double c = number_at(tokens[k], file, n);
          if (!std::isfinite(c))
            fail_line(file, n, "vertex colour is not finite (" + describe_non_finite(c) + ")");
          soup.colors.push_back(c);
        }
      } else {
        all_colored = false;
      }
    } else if (key == "vn") {
      if (values != 3)
        fail_line(file, n, "normal has " + std::to_string(values) + " values (expected 3)");
      for (size_t k = 1; k <= 3; ++k) {
        const double x = number_at(tokens[k], file, n);
        if (!std::isfinite(x))
          fail_line(file, n, "normal is not finite (" + describe_non_finite(x) + ")");
        normals.push_back(x);
      }
    } else if (key == "vt") {
      if (values < 1 || values > 3) {
        fail_line(file, n,
                  "texture coordinate has " + std::to_string(values) + " values (expected 1 to 3)");
      }
      for (size_t k = 1; k <= 2; ++k) {
        const double x = k <= values ? number_at(tokens[k], file, n) : 0.0;
        if (!std::isfinite(x)) {
          fail_line(file, n, "texture coordinate is not finite (" + describe_non_finite(x) + ")");
        }
        soup.uvs.push_back(x);
      }
    } else if (key == "f") {
      if (values < 3) {
        fail_line(file, n,
                  "face has " + std::to_string(values) + " corner" + (values == 1 ? "" : "s") +
                      " (needs at least 3)");
      }
      corners.clear();
      corner_uvs.clear();
      corner_normals.clear();
      for (size_t k = 1; k <= values; ++k) {
        const std::string_view corner = tokens[k];
        const size_t slash1 = corner.find('/');
        corners.push_back(
            obj_index(corner.substr(0, slash1), soup.vertex_count(), "vertex", file, n));
        std::string_view uv_part, normal_part;
        if (slash1 != std::string_view::npos) {
          const size_t slash2 = corner.find('/', slash1 + 1);
          uv_part = corner.substr(slash1 + 1,
                                  slash2 == std::string_view::npos ? slash2 : slash2 - slash1 - 1);
          if (slash2 != std::string_view::npos) normal_part = corner.substr(slash2 + 1);
        }
        if (uv_part.empty()) {
          every_corner_uv = false;
        } else {
          corner_uvs.push_back(
              obj_index(uv_part, soup.uvs.size() / 2, "texture coordinate", file, n));
        }
        if (normal_part.empty()) {
          every_corner_normal = false;
        } else {
          corner_normals.push_back(obj_index(normal_part, normals.size() / 3, "normal", file, n));
        }
      }
      const size_t before = soup.faces.size();
      add_polygon(soup.faces, corners.data(), corners.size());
      for (size_t f = before; f < soup.faces.size(); f += 4) face_lines.push_back(n);
      if (every_corner_uv) add_polygon(soup.face_uvs, corner_uvs.data(), corner_uvs.size());
      if (every_corner_normal)
        add_polygon(face_normals, corner_normals.data(), corner_normals.size());
    } else if (free_form_obj_statement(key)) {
      fail_line(file, n,
                "free-form geometry (" + quoted(key) +
                    ") is not supported; export the surface as polygons");
    } else if (!ignorable_obj_statement(key)) {
      // An unknown statement is not skipped: a mistyped 'v' would shift every later index.
      fail_line(file, n, "unknown statement " + quoted(key) + "; expected v, vn, vt, f, g, o, s, usemtl, mtllib, l, p or a # comment");
    }
  }
  const size_t nv = soup.vertex_count();
  if (nv == 0) fail(file, "no vertices (empty input)");
  check_obj_range(soup.faces, face_lines, nv, "vertex", "vertices", file);
  if (!all_colored) soup.colors.clear();
  if (!every_corner_uv || soup.faces.empty()) {
    soup.face_uvs.clear();
    soup.uvs.clear();
  } else {
    check_obj_range(soup.face_uvs, face_lines, soup.uvs.size() / 2, "texture coordinate",
                    "texture coordinates", file);
  }
  const size_t n_normals = normals.size() / 3;
  if (soup.faces.empty()) {
    if (n_normals == nv) soup.normals = normals;
  } else if (every_corner_normal) {
    check_obj_range(face_normals, face_lines, n_normals, "normal", "normals", file);
    // One normal per vertex: every vertex used with exactly one normal index.
    std::vector<int> normal_of(nv, -1);
    bool one_each = true;
    for (size_t c = 0; c < soup.faces.size() && one_each; ++c) {
      const int v = soup.faces[c];
      if (v < 0) continue;
      int& assigned = normal_of[static_cast<size_t>(v)];
      if (assigned < 0) assigned = face_normals[c];
      one_each = assigned == face_normals[c];
    }
    one_each = one_each && std::find(normal_of.begin(), normal_of.end(), -1) == normal_of.end();
    if (one_each) {
      soup.normals.resize(3 * nv);
      for (size_t v = 0; v < nv; ++v) {
        for (size_t k = 0; k < 3; ++k)
          soup.normals[3 * v + k] = normals[3 * static_cast<size_t>(normal_of[v]) + k];
      }
    }
  }
  return soup;
}

std::string write_obj(const std::string& /*path*/, const Mesh& mesh,
                      const SaveOptions& /*options*/) {
  std::string out = "# head_recon\n";
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    out += 'v';
    append_row(out, mesh.V, v);
    if (mesh.has_colors()) append_row(out, mesh.C, v);
    out += '\n';
  }
  const bool uvs = mesh.has_uvs(), normals = mesh.has_normals();
  if (uvs) {
    for (Eigen::Index t = 0; t < mesh.UV.rows(); ++t) {
      out += "vt";
      append_row(out, mesh.UV, t);
      out += '\n';
    }
  }
  if (normals) {
    for (Eigen::Index v = 0; v < mesh.N.rows(); ++v) {
      out += "vn";
      append_row(out, mesh.N, v);
      out += '\n';
    }
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += 'f';
    for (int k = 0; k < face_size(mesh.F, f); ++k) {
      out += ' ';
      append_integer(out, mesh.F(f, k) + 1);
      if (uvs || normals) out += '/';
      if (uvs) append_integer(out, mesh.FUV(f, k) + 1);
      if (normals) {
        out += '/';
        append_integer(out, mesh.F(f, k) + 1);
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace head_recon::io_detail
