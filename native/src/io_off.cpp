// OFF with its C, N and ST prefixes (COFF, NOFF, CNOFF, STOFF); integer colours are
// scaled from [0, 255].
#include "io_formats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io_text.h"

namespace head_recon::io_detail {

Soup read_off(const std::string& file, std::string_view text, const LoadOptions& /*options*/) {
  LineCursor lines(text);
  std::string_view line;
  std::vector<std::string_view> tokens;
  // Next line with content (comments stripped); false at the end.
  auto next_tokens = [&]() {
    while (lines.next(line)) {
      split(strip_comment(line), tokens);
      if (!tokens.empty()) return true;
    }
    return false;
  };
  if (!next_tokens()) fail(file, "no vertices (empty input)");
  const std::string_view keyword = tokens[0];
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF") {
    fail_line(
        file, lines.line_number(),
        "not an OFF file (expected OFF, COFF, NOFF, CNOFF or STOFF, got " + quoted(keyword) + ")");
  }
  bool has_normals = false, has_colors = false, has_texture = false;
  std::string_view prefix = keyword.substr(0, keyword.size() - 3);
  if (prefix.substr(0, 2) == "ST") {
    has_texture = true;
    prefix.remove_prefix(2);
  }
  for (char c : prefix) {
    if (c == 'C')
      has_colors = true;
    else if (c == 'N')
      has_normals = true;
    else
      fail_line(file, lines.line_number(), "unsupported OFF variant " + quoted(keyword));
  }
  std::vector<std::string_view> counts(tokens.begin() + 1, tokens.end());
  if (!counts.empty() && counts[0] == "BINARY") fail(file, "binary OFF is not supported");
  if (counts.empty()) {
    if (!next_tokens()) fail(file, "no vertices (empty input)");
    counts = tokens;
  }
  if (counts.size() < 2) fail_line(file, lines.line_number(), "expected vertex and face counts");
  const long long nv = integer_at(counts[0], file, lines.line_number());
  const long long nf = integer_at(counts[1], file, lines.line_number());
  if (nv < 0 || nf < 0) fail_line(file, lines.line_number(), "negative vertex or face count");
  if (nv == 0) fail(file, "no vertices (empty input)");
  if (nv > std::numeric_limits<int>::max()) fail(file, "too many vertices for 32-bit indices");

  Soup soup;
  const size_t reserve = std::min<size_t>(static_cast<size_t>(nv), text.size());
  soup.positions.reserve(3 * reserve);
  const size_t base = 3 + (has_normals ? 3 : 0);
  for (long long i = 0; i < nv; ++i) {
    if (!next_tokens()) {
      fail(file, "file ends after " + std::to_string(i) + " of " + std::to_string(nv) +
                     " vertices (truncated?)");
    }
    const long n = lines.line_number();
    const size_t needed = base + (has_colors ? 3 : 0) + (has_texture ? 2 : 0);
    if (tokens.size() < needed) {
      fail_line(file, n,
                "vertex " + std::to_string(i) + " has " + std::to_string(tokens.size()) +
                    " values, expected " + std::to_string(needed));
    }
    for (size_t k = 0; k < 3; ++k) {
      const double x = number_at(tokens[k], file, n);
      if (!std::isfinite(x)) {
        fail_line(file, n,
                  "vertex " + std::to_string(i) + " has a non-finite coordinate (" +
                      describe_non_finite(x) + ")");
      }
      soup.positions.push_back(x);
    }
    for (size_t k = 3; k < base; ++k) {
      const double x = number_at(tokens[k], file, n);
      if (!std::isfinite(x))
        fail_line(file, n, "vertex " + std::to_string(i) + " has a non-finite normal");
      soup.normals.push_back(x);
    }
    size_t next = base;
    if (has_colors) {
      const size_t channels = tokens.size() - (has_texture ? 2 : 0) - base;  // r g b or r g b a
      if (channels != 3 && channels != 4)
        fail_line(file, n, "vertex colour must have 3 or 4 channels");
      bool integers = true;
      for (size_t k = base; k < base + 3; ++k) integers = integers && !looks_like_float(tokens[k]);
      for (size_t k = base; k < base + 3; ++k) {
        const double c = number_at(tokens[k], file, n) / (integers ? 255.0 : 1.0);
        if (!std::isfinite(c))
          fail_line(file, n, "vertex " + std::to_string(i) + " has a non-finite colour");
        soup.colors.push_back(c);
      }
      next = base + channels;
    }
    if (has_texture) {
      for (size_t k = next; k < next + 2; ++k) {
        const double u = number_at(tokens[k], file, n);
        if (!std::isfinite(u))
          fail_line(file, n,
                    "vertex " + std::to_string(i) + " has a non-finite texture coordinate");
        soup.uvs.push_back(u);
      }
    }
  }
  std::vector<int> corners;
  soup.faces.reserve(4 * std::min<size_t>(static_cast<size_t>(nf), text.size()));
  for (long long f = 0; f < nf; ++f) {
    if (!next_tokens()) {
      fail(file, "file ends after " + std::to_string(f) + " of " + std::to_string(nf) +
                     " faces (truncated?)");
    }
    const long n = lines.line_number();
    const long long count = integer_at(tokens[0], file, n);
    if (count < 3) {
      fail_line(file, n,
                "face " + std::to_string(f) + " has " + std::to_string(count) + " corner" +
                    (count == 1 ? "" : "s") + " (needs at least 3)");
    }
    if (tokens.size() < static_cast<size_t>(count) + 1) {
      fail_line(file, n,
                "face " + std::to_string(f) + " lists " + std::to_string(tokens.size() - 1) +
                    " of its " + std::to_string(count) + " corners");
    }
    corners.clear();
    for (long long k = 1; k <= count; ++k) {
      const long long v = integer_at(tokens[static_cast<size_t>(k)], file, n);
      if (v < 0 || v >= nv) {
        fail_line(file, n,
                  "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                      ", but the file has " + std::to_string(nv) + " vertices");
      }
      corners.push_back(static_cast<int>(v));
    }
    add_polygon(soup.faces, corners.data(), corners.size());
  }
  if (has_texture && !soup.faces.empty()) {
    soup.face_uvs = soup.faces;  // per-vertex texture coordinates
  } else {
    soup.uvs.clear();
  }
  return soup;
}

std::string write_off(const std::string& /*path*/, const Mesh& mesh,
                      const SaveOptions& /*options*/) {
  std::string out =
      std::string(mesh.has_colors() ? "C" : "") + (mesh.has_normals() ? "N" : "") + "OFF\n";
  out += std::to_string(mesh.V.rows()) + " " + std::to_string(mesh.F.rows()) + " 0\n";
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    append_position_and_normal(out, mesh, v);
    if (mesh.has_colors()) {
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        append_double(out, mesh.C(v, k), true);  // a decimal point marks float colours
      }
      out += " 1.0";
    }
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) append_counted_face(out, mesh.F, f);
  return out;
}

}  // namespace head_recon::io_detail
