#pragma once
// Internal to the mesh readers and writers (io*.cpp): the one-line errors they throw, the
// line and token cursors of the text formats, numbers read from tokens and written as the
// shortest text that reads back to the same double.

#include <Eigen/Core>
#include <charconv>
#include <string>
#include <string_view>
#include <vector>

#include "head_recon/mesh.h"

namespace head_recon::io_detail {

// --- errors ---------------------------------------------------------------------------

/// Throws InvalidInput "<file>: <problem>", the problem made printable (see printable).
[[noreturn]] void fail(const std::string& file, const std::string& problem);
/// Throws InvalidInput "<file>: line <line>: <problem>".
[[noreturn]] void fail_line(const std::string& file, long line, const std::string& problem);
/// The bytes as printable ASCII: others (control bytes and bytes >= 0x7f) as \\xNN, cut
/// after max_bytes with "...". Messages never echo raw bytes of a file.
std::string printable(std::string_view bytes, size_t max_bytes);
/// The token in single quotes, printable, cut after 40 bytes.
std::string quoted(std::string_view token);
/// "nan", "inf" or "-inf".
std::string describe_non_finite(double x);

// --- reading text ---------------------------------------------------------------------

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/// Lines of a text buffer, numbered from 1; "\r\n" endings are handled.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text, size_t start = 0) : text_(text), pos_(start) {}

  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_;
    return true;
  }
  long line_number() const { return line_; }
  size_t position() const { return pos_; }

 private:
  std::string_view text_;
  size_t pos_;
  long line_ = 0;
};

/// Whitespace-separated tokens of a text buffer, tracking the line number.
class TokenCursor {
 public:
  TokenCursor(std::string_view text, long first_line) : text_(text), line_(first_line) {}

  bool next(std::string_view& token) {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    token = text_.substr(start, pos_ - start);
    return true;
  }
  long line_number() const { return line_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  long line_;
};

/// The line up to its first '#'.
inline std::string_view strip_comment(std::string_view line) {
  const size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

/// Splits at whitespace (and at ',' and ';' when `commas`) into `tokens`, which is
/// cleared first.
inline void split(std::string_view line, std::vector<std::string_view>& tokens,
                  bool commas = false) {
  tokens.clear();
  size_t i = 0;
  auto separator = [&](char c) { return is_space(c) || (commas && (c == ',' || c == ';')); };
  while (i < line.size()) {
    while (i < line.size() && separator(line[i])) ++i;
    if (i >= line.size()) break;
    const size_t start = i;
    while (i < line.size() && !separator(line[i])) ++i;
    tokens.push_back(line.substr(start, i - start));
  }
}

/// The token as a double (see parse_double); else fails "malformed number '<token>'".
double number_at(std::string_view token, const std::string& file, long line);
/// The token as an integer (see parse_integer); else fails "malformed integer '<token>'".
long long integer_at(std::string_view token, const std::string& file, long line);

/// Number with a decimal point or exponent, or nan/inf: read back as floating point by
/// readers that tell integer colours from float ones (OFF).
inline bool looks_like_float(std::string_view token) {
  return token.find_first_of(".eEnNiI") != std::string_view::npos;
}

// --- writing text ---------------------------------------------------------------------

/// Appends the shortest text that reads back to `x`; with `force_point`, "1" is "1.0".
inline void append_double(std::string& out, double x, bool force_point = false) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  out.append(buffer, result.ptr);
  if (force_point &&
      !looks_like_float(std::string_view(buffer, static_cast<size_t>(result.ptr - buffer)))) {
    out += ".0";
  }
}

inline void append_integer(std::string& out, long long x) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  out.append(buffer, result.ptr);
}

/// Appends " x y ..." for row `row` of M.
inline void append_row(std::string& out, const Eigen::MatrixXd& M, Eigen::Index row) {
  for (Eigen::Index k = 0; k < M.cols(); ++k) {
    out += ' ';
    append_double(out, M(row, k));
  }
}

/// Appends "x y z" of vertex v and, when the mesh has normals, " nx ny nz" (no newline).
inline void append_position_and_normal(std::string& out, const Mesh& mesh, Eigen::Index v) {
  for (int k = 0; k < 3; ++k) {
    if (k > 0) out += ' ';
    append_double(out, mesh.V(v, k));
  }
  if (mesh.has_normals()) append_row(out, mesh.N, v);
}

/// Appends "n i j k ...\n": the corner count and the 0-based vertex indices of face f (the
/// face lines of ASCII PLY and OFF).
inline void append_counted_face(std::string& out, const Eigen::MatrixXi& F, Eigen::Index f) {
  const int corners = face_size(F, f);
  append_integer(out, corners);
  for (int k = 0; k < corners; ++k) {
    out += ' ';
    append_integer(out, F(f, k));
  }
  out += '\n';
}

}  // namespace head_recon::io_detail
