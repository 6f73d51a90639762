// XYZ point clouds: 3, 6 or 9 columns a line (x y z, normals and/or colours).
#include "io_formats.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "io_text.h"

namespace head_recon::io_detail {

Soup read_xyz(const std::string& file, std::string_view text, const LoadOptions& /*options*/) {
  LineCursor lines(text);
  std::string_view line;
  std::vector<std::string_view> tokens;
  std::vector<double> extra;  // columns after x y z
  size_t columns = 0;
  long first_line = 0;
  Soup soup;
  while (lines.next(line)) {
    split(strip_comment(line), tokens, true);
    if (tokens.empty()) continue;
    const long n = lines.line_number();
    if (columns == 0) {
      columns = tokens.size();
      first_line = n;
      if (columns != 3 && columns != 6 && columns != 9) {
        fail_line(file, n,
                  std::to_string(columns) +
                      " values (expected 3: x y z, 6: with normals or colours, or 9: with both)");
      }
    } else if (tokens.size() != columns) {
      fail_line(file, n,
                std::to_string(tokens.size()) + " values, but line " + std::to_string(first_line) +
                    " has " + std::to_string(columns));
    }
    for (size_t k = 0; k < columns; ++k) {
      const double x = number_at(tokens[k], file, n);
      if (!std::isfinite(x)) {
        fail_line(
            file, n,
            std::string(k < 3 ? "point has a non-finite coordinate (" : "non-finite value (") +
                describe_non_finite(x) + ")");
      }
      if (k < 3)
        soup.positions.push_back(x);
      else
        extra.push_back(x);
    }
  }
  if (soup.positions.empty()) fail(file, "no vertices (empty input)");
  const size_t nv = soup.vertex_count();
  bool six_are_normals = columns == 6;
  if (columns == 6) {
    for (size_t v = 0; v < nv && six_are_normals; ++v) {
      const double* e = &extra[3 * v];
      six_are_normals = std::abs(std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) - 1.0) < 1e-2;
    }
  }
  const size_t stride = columns - 3;
  if (columns == 9 || six_are_normals) {
    soup.normals.resize(3 * nv);
    for (size_t v = 0; v < nv; ++v) std::copy_n(&extra[stride * v], 3, &soup.normals[3 * v]);
  }
  if (columns == 9 || (columns == 6 && !six_are_normals)) {
    const size_t offset = columns == 9 ? 3 : 0;
    soup.colors.resize(3 * nv);
    double max_value = 0;
    for (size_t v = 0; v < nv; ++v) {
      for (size_t k = 0; k < 3; ++k) {
        soup.colors[3 * v + k] = extra[stride * v + offset + k];
        max_value = std::max(max_value, soup.colors[3 * v + k]);
      }
    }
    if (max_value > 1.0) {
      for (double& c : soup.colors) c /= 255.0;
    }
  }
  return soup;
}

std::string write_xyz(const std::string& /*path*/, const Mesh& mesh,
                      const SaveOptions& /*options*/) {
  std::string out;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    append_position_and_normal(out, mesh, v);
    out += '\n';
  }
  return out;
}

}  // namespace head_recon::io_detail
