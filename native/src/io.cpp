// Mesh and point-cloud readers and writers for OBJ, PLY, STL, OFF and XYZ.
//
// The readers are written here instead of using OpenMesh's because OpenMesh's reader
// reports success on invalid input: it silently drops a `v nan 1 0` line (shifting every
// later face index), drops faces with out-of-range indices, and duplicates vertices to
// resolve non-manifold edges, which changes a template's vertex order. These readers keep
// vertices and faces exactly in file order and reject every such file with a one-line
// message naming the file and the problem. Each file is read with one fread into memory;
// text is parsed with std::from_chars on that buffer.
#include "head_recon/io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

// --- errors ---------------------------------------------------------------------------

[[noreturn]] void fail(const std::string& file, const std::string& problem) {
  throw InvalidInput(file + ": " + problem);
}

[[noreturn]] void fail_line(const std::string& file, long line, const std::string& problem) {
  fail(file, "line " + std::to_string(line) + ": " + problem);
}

std::string quoted(std::string_view token) {
  constexpr size_t kMax = 40;
  if (token.size() > kMax) return "'" + std::string(token.substr(0, kMax)) + "...'";
  return "'" + std::string(token) + "'";
}

std::string describe_non_finite(double x) {
  if (std::isnan(x)) return "nan";
  return x > 0 ? "inf" : "-inf";
}

// --- files ----------------------------------------------------------------------------

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "cannot open file (it is a directory)");
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) fail(path, std::string("cannot open file (") + std::strerror(errno) + ")");
  if (std::fseek(file.get(), 0, SEEK_END) != 0) fail(path, "cannot read file (not seekable)");
  const long size = std::ftell(file.get());
  if (size < 0) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  std::rewind(file.get());
  std::string data(static_cast<size_t>(size), '\0');
  if (size > 0 && std::fread(data.data(), 1, data.size(), file.get()) != data.size()) {
    fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  }
  return data;
}

void write_file(const std::string& path, const std::string& data) {
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "wb"));
  if (!file) fail(path, std::string("cannot open file for writing (") + std::strerror(errno) + ")");
  if (std::fwrite(data.data(), 1, data.size(), file.get()) != data.size()) {
    fail(path, std::string("write failed (") + std::strerror(errno) + ")");
  }
  std::FILE* raw = file.release();
  if (std::fclose(raw) != 0) fail(path, std::string("write failed (") + std::strerror(errno) + ")");
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// --- text -----------------------------------------------------------------------------

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

// Lines of a text buffer, numbered from 1; "\r\n" endings are handled.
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

// Whitespace-separated tokens of a text buffer, tracking the line number.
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

std::string_view strip_comment(std::string_view line) {
  const size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

// Splits at whitespace (and at `extra` separators) into `tokens`, which is cleared first.
void split(std::string_view line, std::vector<std::string_view>& tokens, bool commas = false) {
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

bool parse_double(std::string_view token, double& value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto result = std::from_chars(first, last, value);
  if (result.ptr != last) return false;
  if (result.ec == std::errc::result_out_of_range) {
    // Overflow or underflow: strtod gives +-HUGE_VAL (rejected later as non-finite) or a
    // denormal/zero, which is the nearest representable value.
    const std::string copy(first, last);
    value = std::strtod(copy.c_str(), nullptr);
    return true;
  }
  return result.ec == std::errc();
}

bool parse_integer(std::string_view token, long long& value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto result = std::from_chars(first, last, value);
  return result.ec == std::errc() && result.ptr == last;
}

double number_at(std::string_view token, const std::string& file, long line) {
  double value = 0;
  if (!parse_double(token, value)) fail_line(file, line, "malformed number " + quoted(token));
  return value;
}

long long integer_at(std::string_view token, const std::string& file, long line) {
  long long value = 0;
  if (!parse_integer(token, value)) fail_line(file, line, "malformed integer " + quoted(token));
  return value;
}

// Number with a decimal point or exponent, or nan/inf: read back as floating point by
// readers that tell integer colours from float ones (OFF).
bool looks_like_float(std::string_view token) {
  return token.find_first_of(".eEnNiI") != std::string_view::npos;
}

void append_double(std::string& out, double x, bool force_point = false) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  out.append(buffer, result.ptr);
  if (force_point &&
      !looks_like_float(std::string_view(buffer, static_cast<size_t>(result.ptr - buffer)))) {
    out += ".0";
  }
}

void append_integer(std::string& out, long long x) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  out.append(buffer, result.ptr);
}

// --- assembling a Mesh ------------------------------------------------------------------

// Parsed geometry before it becomes a Mesh: flat row-major arrays, faces as 4 slots with -1
// padding triangles.
struct Soup {
  std::vector<double> positions;  // 3 per vertex
  std::vector<double> normals;    // 3 per vertex or empty
  std::vector<double> colors;     // 3 per vertex or empty
  std::vector<double> uvs;        // 2 per texture coordinate or empty
  std::vector<int> faces;         // 4 per face
  std::vector<int> face_uvs;      // 4 per face or empty

  size_t vertex_count() const { return positions.size() / 3; }
};

// Appends a polygon of n >= 3 corners as a triangle or quad, or as a fan of triangles.
void add_polygon(std::vector<int>& faces, const int* corners, size_t n) {
  if (n <= 4) {
    for (size_t k = 0; k < 4; ++k) faces.push_back(k < n ? corners[k] : -1);
    return;
  }
  for (size_t k = 1; k + 1 < n; ++k) {
    faces.insert(faces.end(), {corners[0], corners[k], corners[k + 1], -1});
  }
}

Eigen::MatrixXd matrix_from(const std::vector<double>& flat, Eigen::Index cols) {
  const Eigen::Index rows = static_cast<Eigen::Index>(flat.size()) / cols;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(flat.data(), rows, cols);
}

Eigen::MatrixXi faces_from(const std::vector<int>& flat, bool quads) {
  const Eigen::Index rows = static_cast<Eigen::Index>(flat.size() / 4);
  Eigen::MatrixXi F(rows, quads ? 4 : 3);
  for (Eigen::Index f = 0; f < rows; ++f) {
    for (Eigen::Index k = 0; k < F.cols(); ++k) F(f, k) = flat[static_cast<size_t>(4 * f + k)];
  }
  return F;
}

Mesh to_mesh(const Soup& soup, const LoadOptions& options) {
  Mesh mesh;
  mesh.V = matrix_from(soup.positions, 3);
  bool quads = false;
  for (size_t f = 0; f < soup.faces.size() / 4; ++f) quads = quads || soup.faces[4 * f + 3] >= 0;
  mesh.F = soup.faces.empty() ? Eigen::MatrixXi(0, 3) : faces_from(soup.faces, quads);
  if (options.read_attributes) {
    if (!soup.normals.empty()) mesh.N = matrix_from(soup.normals, 3);
    if (!soup.colors.empty()) mesh.C = matrix_from(soup.colors, 3);
  }
  if (!soup.uvs.empty() && !soup.face_uvs.empty()) {
    mesh.UV = matrix_from(soup.uvs, 2);
    mesh.FUV = faces_from(soup.face_uvs, quads);
  }
  return mesh;
}

// --- OBJ ------------------------------------------------------------------------------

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

Soup read_obj(const std::string& file, std::string_view text) {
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
    }
    // Other statements (o, g, s, usemtl, mtllib, l, p, vp, ...) carry nothing a Mesh holds.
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

// --- PLY ------------------------------------------------------------------------------

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

bool ply_type(std::string_view name, PlyType& type) {
  static const std::pair<const char*, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [key, value] : kTypes) {
    if (name == key) {
      type = value;
      return true;
    }
  }
  return false;
}

size_t ply_size(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool ply_is_integer(PlyType type) { return type != PlyType::kFloat32 && type != PlyType::kFloat64; }

template <typename T>
T load_raw(const char* p, bool swap) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

/// One binary PLY value of `type` at p, converted to R (byte-swapped when `swap`).
template <typename R>
R load_as(const char* p, PlyType type, bool swap) {
  switch (type) {
    case PlyType::kInt8:
      return static_cast<R>(load_raw<std::int8_t>(p, swap));
    case PlyType::kUint8:
      return static_cast<R>(load_raw<std::uint8_t>(p, swap));
    case PlyType::kInt16:
      return static_cast<R>(load_raw<std::int16_t>(p, swap));
    case PlyType::kUint16:
      return static_cast<R>(load_raw<std::uint16_t>(p, swap));
    case PlyType::kInt32:
      return static_cast<R>(load_raw<std::int32_t>(p, swap));
    case PlyType::kUint32:
      return static_cast<R>(load_raw<std::uint32_t>(p, swap));
    case PlyType::kFloat32:
      return static_cast<R>(load_raw<float>(p, swap));
    case PlyType::kFloat64:
      return static_cast<R>(load_raw<double>(p, swap));
  }
  return R{};
}

double load_number(const char* p, PlyType type, bool swap) { return load_as<double>(p, type, swap); }

// Float types are rejected for counts and indices when the header is read.
long long load_integer(const char* p, PlyType type, bool swap) { return load_as<long long>(p, type, swap); }

class BinaryPlySource {
 public:
  BinaryPlySource(std::string_view data, bool swap)
      : p_(data.data()), end_(data.data() + data.size()), swap_(swap) {}

  bool number(PlyType type, double& value) {
    const size_t n = ply_size(type);
    if (static_cast<size_t>(end_ - p_) < n) return false;
    value = load_number(p_, type, swap_);
    p_ += n;
    return true;
  }
  bool integer(PlyType type, long long& value) {
    const size_t n = ply_size(type);
    if (static_cast<size_t>(end_ - p_) < n) return false;
    value = load_integer(p_, type, swap_);
    p_ += n;
    return true;
  }
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }
  std::string where() const { return ""; }

 private:
  const char* p_;
  const char* end_;
  bool swap_;
};

class AsciiPlySource {
 public:
  AsciiPlySource(std::string_view text, long first_line, const std::string& file)
      : tokens_(text, first_line), size_(text.size()), file_(file) {}

  bool number(PlyType type, double& value) {
    std::string_view token;
    if (!tokens_.next(token)) return false;
    if (ply_is_integer(type)) {
      value = static_cast<double>(integer_at(token, file_, tokens_.line_number()));
    } else {
      value = number_at(token, file_, tokens_.line_number());
    }
    return true;
  }
  bool integer(PlyType, long long& value) {
    std::string_view token;
    if (!tokens_.next(token)) return false;
    value = integer_at(token, file_, tokens_.line_number());
    return true;
  }
  size_t remaining() const { return size_; }
  std::string where() const { return "line " + std::to_string(tokens_.line_number()) + ": "; }

 private:
  TokenCursor tokens_;
  size_t size_;
  const std::string& file_;
};

std::string plural_of(const PlyElement& element) {
  if (element.name == "vertex") return "vertices";
  if (element.name == "face") return "faces";
  return "'" + element.name + "' elements";
}

[[noreturn]] void fail_truncated(const std::string& file, long long done,
                                 const PlyElement& element) {
  fail(file, "file ends after " + std::to_string(done) + " of " + std::to_string(element.count) +
                 " " + plural_of(element) + " (truncated?)");
}

int find_property(const PlyElement& element, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    for (size_t p = 0; p < element.properties.size(); ++p) {
      if (element.properties[p].name == name) return static_cast<int>(p);
    }
  }
  return -1;
}

// Integer colour channels are scaled to [0, 1] by the largest value of 8 or 16 bits.
double color_divisor(PlyType type) {
  switch (type) {
    case PlyType::kFloat32:
    case PlyType::kFloat64:
      return 1.0;
    case PlyType::kUint16:
      return 65535.0;
    default:
      return 255.0;
  }
}

template <class Source>
void read_ply_body(Source& source, const std::vector<PlyElement>& elements, long long n_vertices,
                   const std::string& file, Soup& soup) {
  std::vector<int> corners;
  for (const PlyElement& element : elements) {
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    const std::vector<PlyProperty>& props = element.properties;
    int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, red = -1, green = -1, blue = -1,
        indices = -1;
    if (is_vertex) {
      x = find_property(element, {"x"});
      y = find_property(element, {"y"});
      z = find_property(element, {"z"});
      nx = find_property(element, {"nx"});
      ny = find_property(element, {"ny"});
      nz = find_property(element, {"nz"});
      red = find_property(element, {"red", "diffuse_red", "r"});
      green = find_property(element, {"green", "diffuse_green", "g"});
      blue = find_property(element, {"blue", "diffuse_blue", "b"});
      const size_t reserve =
          std::min<size_t>(static_cast<size_t>(element.count), source.remaining());
      soup.positions.reserve(3 * reserve);
      if (nx >= 0 && ny >= 0 && nz >= 0) soup.normals.reserve(3 * reserve);
      if (red >= 0 && green >= 0 && blue >= 0) soup.colors.reserve(3 * reserve);
    }
    if (is_face) {
      indices = find_property(element, {"vertex_indices", "vertex_index"});
      soup.faces.reserve(4 *
                         std::min<size_t>(static_cast<size_t>(element.count), source.remaining()));
    }
    const bool normals = nx >= 0 && ny >= 0 && nz >= 0,
               colors = red >= 0 && green >= 0 && blue >= 0;
    std::vector<double> values(props.size(), 0.0);
    for (long long i = 0; i < element.count; ++i) {
      for (size_t p = 0; p < props.size(); ++p) {
        const PlyProperty& prop = props[p];
        if (!prop.is_list) {
          if (!source.number(prop.type, values[p])) fail_truncated(file, i, element);
          continue;
        }
        long long count = 0;
        if (!source.integer(prop.count_type, count)) fail_truncated(file, i, element);
        if (static_cast<int>(p) == indices) {
          if (count < 3) {
            fail(file, source.where() + "face " + std::to_string(i) + " has " +
                           std::to_string(count) + " corner" + (count == 1 ? "" : "s") +
                           " (needs at least 3)");
          }
          corners.clear();
          for (long long k = 0; k < count; ++k) {
            long long v = 0;
            if (!source.integer(prop.type, v)) fail_truncated(file, i, element);
            if (v < 0 || v >= n_vertices) {
              fail(file, source.where() + "face " + std::to_string(i) + " refers to vertex " +
                             std::to_string(v) + ", but the file has " +
                             std::to_string(n_vertices) + " vertices");
            }
            corners.push_back(static_cast<int>(v));
          }
          add_polygon(soup.faces, corners.data(), corners.size());
        } else {
          if (count < 0)
            fail(file, source.where() + "negative list length in " + plural_of(element));
          double ignored = 0;
          for (long long k = 0; k < count; ++k) {
            if (!source.number(prop.type, ignored)) fail_truncated(file, i, element);
          }
        }
      }
      if (is_vertex) {
        // Appends three properties of vertex i (divided by `divisor(k)`) to `out`,
        // rejecting NaN/Inf with a message that says which attribute it was.
        auto append = [&](const int (&k3)[3], const char* what, auto divisor, std::vector<double>& out) {
          for (int k : k3) {
            const double value = values[static_cast<size_t>(k)] / divisor(k);
            if (!std::isfinite(value)) {
              fail(file, "vertex " + std::to_string(i) + " has a non-finite " + what + " (" +
                             describe_non_finite(value) + ")");
            }
            out.push_back(value);
          }
        };
        const auto one = [](int) { return 1.0; };
        append({x, y, z}, "coordinate", one, soup.positions);
        if (normals) append({nx, ny, nz}, "normal", one, soup.normals);
        if (colors)
          append({red, green, blue}, "colour",
                 [&](int k) { return color_divisor(props[static_cast<size_t>(k)].type); }, soup.colors);
      }
    }
  }
}

Soup read_ply(const std::string& file, std::string_view data) {
  LineCursor lines(data);
  std::string_view line;
  std::vector<std::string_view> tokens;
  if (!lines.next(line) || line != "ply")
    fail(file, "not a PLY file (the first line is not 'ply')");
  enum class Format { kNone, kAscii, kLittle, kBig } format = Format::kNone;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (!ended && lines.next(line)) {
    const long n = lines.line_number();
    split(line, tokens);
    if (tokens.empty()) continue;
    const std::string_view key = tokens[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
    } else if (key == "format") {
      if (tokens.size() < 2) fail_line(file, n, "format line without a format");
      if (tokens[1] == "ascii")
        format = Format::kAscii;
      else if (tokens[1] == "binary_little_endian")
        format = Format::kLittle;
      else if (tokens[1] == "binary_big_endian")
        format = Format::kBig;
      else
        fail_line(file, n, "unknown PLY format " + quoted(tokens[1]));
    } else if (key == "element") {
      if (tokens.size() != 3) fail_line(file, n, "element line must be 'element <name> <count>'");
      PlyElement element;
      element.name = std::string(tokens[1]);
      element.count = integer_at(tokens[2], file, n);
      if (element.count < 0) fail_line(file, n, "negative element count");
      elements.push_back(std::move(element));
    } else if (key == "property") {
      if (elements.empty()) fail_line(file, n, "property before any element");
      PlyProperty prop;
      if (tokens.size() == 5 && tokens[1] == "list") {
        prop.is_list = true;
        if (!ply_type(tokens[2], prop.count_type))
          fail_line(file, n, "unknown property type " + quoted(tokens[2]));
        if (!ply_type(tokens[3], prop.type))
          fail_line(file, n, "unknown property type " + quoted(tokens[3]));
        if (!ply_is_integer(prop.count_type))
          fail_line(file, n, "list length type must be an integer type");
        prop.name = std::string(tokens[4]);
      } else if (tokens.size() == 3) {
        if (!ply_type(tokens[1], prop.type))
          fail_line(file, n, "unknown property type " + quoted(tokens[1]));
        prop.name = std::string(tokens[2]);
      } else {
        fail_line(file, n,
                  "property line must be 'property <type> <name>' or 'property list <type> <type> "
                  "<name>'");
      }
      elements.back().properties.push_back(std::move(prop));
    } else {
      fail_line(file, n, "unexpected header line " + quoted(line));
    }
  }
  if (!ended) fail(file, "PLY header has no end_header line (truncated?)");
  if (format == Format::kNone) fail(file, "PLY header has no format line");

  long long n_vertices = 0;
  bool has_vertex = false;
  for (const PlyElement& element : elements) {
    if (element.name == "vertex") {
      if (has_vertex) fail(file, "PLY header has two vertex elements");
      has_vertex = true;
      n_vertices = element.count;
      for (const char* axis : {"x", "y", "z"}) {
        const int p = find_property(element, {axis});
        if (p < 0) fail(file, std::string("vertex element has no '") + axis + "' property");
        if (element.properties[static_cast<size_t>(p)].is_list)
          fail(file, std::string("vertex property '") + axis + "' is a list");
      }
      for (const char* name : {"nx", "ny", "nz", "red", "green", "blue"}) {
        const int p = find_property(element, {name});
        if (p >= 0 && element.properties[static_cast<size_t>(p)].is_list) {
          fail(file, std::string("vertex property '") + name + "' is a list");
        }
      }
    } else if (element.name == "face" && element.count > 0) {
      const int p = find_property(element, {"vertex_indices", "vertex_index"});
      if (p < 0) fail(file, "face element has no vertex_indices list");
      const PlyProperty& prop = element.properties[static_cast<size_t>(p)];
      if (!prop.is_list) fail(file, "face property '" + prop.name + "' is not a list");
      if (!ply_is_integer(prop.type)) fail(file, "face vertex indices must have an integer type");
    }
  }
  if (n_vertices == 0) fail(file, "no vertices (empty input)");
  if (n_vertices > std::numeric_limits<int>::max())
    fail(file, "too many vertices for 32-bit indices");

  Soup soup;
  const std::string_view body = data.substr(std::min(lines.position(), data.size()));
  if (format == Format::kAscii) {
    AsciiPlySource source(body, lines.line_number() + 1, file);
    read_ply_body(source, elements, n_vertices, file, soup);
  } else {
    const bool file_little = format == Format::kLittle;
    BinaryPlySource source(body, file_little != host_is_little_endian());
    read_ply_body(source, elements, n_vertices, file, soup);
  }
  return soup;
}

// --- STL ------------------------------------------------------------------------------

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

// --- OFF ------------------------------------------------------------------------------

Soup read_off(const std::string& file, std::string_view text) {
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

// --- XYZ ------------------------------------------------------------------------------

Soup read_xyz(const std::string& file, std::string_view text) {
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

// --- writers --------------------------------------------------------------------------

void check_for_save(const std::string& path, const Mesh& mesh) {
  validate_mesh(mesh, path);
  auto check_rows = [&](const Eigen::MatrixXd& M, const char* name) {
    if (M.rows() > 0 && (M.rows() != mesh.V.rows() || M.cols() != 3)) {
      fail(path, std::string(name) + " must be #V by 3 (" + std::to_string(mesh.V.rows()) +
                     " by 3), got " + std::to_string(M.rows()) + " by " + std::to_string(M.cols()));
    }
    if (!M.allFinite()) fail(path, std::string(name) + " hold NaN or Inf");
  };
  check_rows(mesh.N, "normals");
  check_rows(mesh.C, "colours");
  if (mesh.has_uvs()) {
    if (mesh.UV.cols() != 2)
      fail(path, "texture coordinates must be #T by 2, got " + std::to_string(mesh.UV.cols()) +
                     " columns");
    if (!mesh.UV.allFinite()) fail(path, "texture coordinates hold NaN or Inf");
    if (mesh.FUV.rows() != mesh.F.rows() || mesh.FUV.cols() != mesh.F.cols()) {
      fail(path, "FUV must have the shape of F");
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      for (int k = 0; k < face_size(mesh.F, f); ++k) {
        if (mesh.FUV(f, k) < 0 || mesh.FUV(f, k) >= mesh.UV.rows()) {
          fail(path, "FUV of face " + std::to_string(f) + " refers to texture coordinate " +
                         std::to_string(mesh.FUV(f, k)) + ", outside 0.." +
                         std::to_string(mesh.UV.rows() - 1));
        }
      }
    }
  }
}

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (!host_is_little_endian()) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

unsigned char color_byte(double c) {
  return static_cast<unsigned char>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

void append_row(std::string& out, const Eigen::MatrixXd& M, Eigen::Index row) {
  for (Eigen::Index k = 0; k < M.cols(); ++k) {
    out += ' ';
    append_double(out, M(row, k));
  }
}

std::string write_obj(const Mesh& mesh) {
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

std::string write_ply(const Mesh& mesh, const SaveOptions& options) {
  const bool binary = options.binary, single = options.binary && options.single_precision;
  const char* real = single ? "float" : "double";
  std::string out = "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment head_recon\n";
  out += "element vertex " + std::to_string(mesh.V.rows()) + "\n";
  for (const char* axis : {"x", "y", "z"})
    out += std::string("property ") + real + " " + axis + "\n";
  if (mesh.has_normals()) {
    for (const char* axis : {"nx", "ny", "nz"})
      out += std::string("property ") + real + " " + axis + "\n";
  }
  if (mesh.has_colors()) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!mesh.is_point_cloud()) {
    out += "element face " + std::to_string(mesh.F.rows()) + "\n";
    out += "property list uchar int vertex_indices\n";
  }
  out += "end_header\n";
  auto put_real = [&](double x) {
    if (single)
      put(out, static_cast<float>(x));
    else
      put(out, x);
  };
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    if (binary) {
      for (int k = 0; k < 3; ++k) put_real(mesh.V(v, k));
      if (mesh.has_normals())
        for (int k = 0; k < 3; ++k) put_real(mesh.N(v, k));
      if (mesh.has_colors())
        for (int k = 0; k < 3; ++k) put(out, color_byte(mesh.C(v, k)));
    } else {
      for (int k = 0; k < 3; ++k) {
        if (k > 0) out += ' ';
        append_double(out, mesh.V(v, k));
      }
      if (mesh.has_normals()) append_row(out, mesh.N, v);
      if (mesh.has_colors()) {
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          append_integer(out, color_byte(mesh.C(v, k)));
        }
      }
      out += '\n';
    }
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int corners = face_size(mesh.F, f);
    if (binary) {
      put(out, static_cast<unsigned char>(corners));
      for (int k = 0; k < corners; ++k) put(out, static_cast<std::int32_t>(mesh.F(f, k)));
    } else {
      append_integer(out, corners);
      for (int k = 0; k < corners; ++k) {
        out += ' ';
        append_integer(out, mesh.F(f, k));
      }
      out += '\n';
    }
  }
  return out;
}

std::string write_off(const Mesh& mesh) {
  std::string out =
      std::string(mesh.has_colors() ? "C" : "") + (mesh.has_normals() ? "N" : "") + "OFF\n";
  out += std::to_string(mesh.V.rows()) + " " + std::to_string(mesh.F.rows()) + " 0\n";
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ' ';
      append_double(out, mesh.V(v, k));
    }
    if (mesh.has_normals()) append_row(out, mesh.N, v);
    if (mesh.has_colors()) {
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        append_double(out, mesh.C(v, k), true);  // a decimal point marks float colours
      }
      out += " 1.0";
    }
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int corners = face_size(mesh.F, f);
    append_integer(out, corners);
    for (int k = 0; k < corners; ++k) {
      out += ' ';
      append_integer(out, mesh.F(f, k));
    }
    out += '\n';
  }
  return out;
}

std::string write_stl(const std::string& path, const Mesh& mesh) {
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

std::string write_xyz(const Mesh& mesh) {
  std::string out;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ' ';
      append_double(out, mesh.V(v, k));
    }
    if (mesh.has_normals()) append_row(out, mesh.N, v);
    out += '\n';
  }
  return out;
}

const char* kSupported = "(use .obj, .ply, .stl, .off or .xyz)";

}  // namespace

Mesh load_mesh(const std::string& path, const LoadOptions& options) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".stl" && ext != ".off" && ext != ".xyz") {
    fail(path, (ext.empty() ? std::string("no file extension ")
                            : "unsupported extension '" + ext + "' ") +
                   kSupported);
  }
  const std::string data = read_file(path);
  const std::string_view text(data);
  if (ext != ".stl" && text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    fail(path, "no vertices (empty input)");
  }
  Soup soup;
  if (ext == ".obj")
    soup = read_obj(path, text);
  else if (ext == ".ply")
    soup = read_ply(path, text);
  else if (ext == ".stl")
    soup = read_stl(path, text, options);
  else if (ext == ".off")
    soup = read_off(path, text);
  else
    soup = read_xyz(path, text);
  Mesh mesh = to_mesh(soup, options);
  validate_mesh(mesh, path);
  return mesh;
}

void save_mesh(const std::string& path, const Mesh& mesh, const SaveOptions& options) {
  const std::string ext = lower_extension(path);
  std::string data;
  if (ext == ".obj" || ext == ".ply" || ext == ".stl" || ext == ".off" || ext == ".xyz") {
    check_for_save(path, mesh);
  }
  if (ext == ".obj")
    data = write_obj(mesh);
  else if (ext == ".ply")
    data = write_ply(mesh, options);
  else if (ext == ".stl")
    data = write_stl(path, mesh);
  else if (ext == ".off")
    data = write_off(mesh);
  else if (ext == ".xyz")
    data = write_xyz(mesh);
  else
    fail(path, (ext.empty() ? std::string("no file extension ")
                            : "unsupported extension '" + ext + "' ") +
                   kSupported);
  write_file(path, data);
}

}  // namespace head_recon
