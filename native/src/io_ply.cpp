// PLY: ascii, binary_little_endian and binary_big_endian; vertex positions, normals and
// colours and the face list are read, every other property and element is skipped.
#include "io_formats.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io_text.h"

namespace head_recon::io_detail {

namespace {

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

double load_number(const char* p, PlyType type, bool swap) {
  return load_as<double>(p, type, swap);
}

// Float types are rejected for counts and indices when the header is read.
long long load_integer(const char* p, PlyType type, bool swap) {
  return load_as<long long>(p, type, swap);
}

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
  /// "" when every byte was read, else what follows the last element.
  std::string trailing() {
    if (p_ == end_) return "";
    return std::to_string(end_ - p_) + " bytes follow the last element";
  }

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
  /// "" when only white space is left, else where the first value after the last element is.
  std::string trailing() {
    std::string_view token;
    if (!tokens_.next(token)) return "";
    return "line " + std::to_string(tokens_.line_number()) + ": " + quoted(token) +
           " follows the last element";
  }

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
        auto append = [&](const int (&k3)[3], const char* what, auto divisor,
                          std::vector<double>& out) {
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
          append(
              {red, green, blue}, "colour",
              [&](int k) { return color_divisor(props[static_cast<size_t>(k)].type); },
              soup.colors);
      }
    }
  }
  const std::string trailing = source.trailing();
  if (!trailing.empty()) {
    fail(file, trailing +
                   " (the header declares fewer elements than the file holds, or the file is not "
                   "one PLY)");
  }
}

// The fewest bytes one entry of `element` takes: its scalars and list lengths in binary, a
// value and a separator per property in ASCII.
unsigned long long min_entry_bytes(const PlyElement& element, bool ascii) {
  unsigned long long bytes = 0;
  for (const PlyProperty& prop : element.properties) {
    bytes += ascii ? 2 : ply_size(prop.is_list ? prop.count_type : prop.type);
  }
  return bytes;
}

// Rejects counts the data after the header cannot hold (so that no count, up to 2^63, is
// looped over) and elements that declare entries but no properties.
void check_counts(const std::string& file, const std::vector<PlyElement>& elements,
                  size_t body_bytes, bool ascii) {
  // One more byte in ASCII: the last value needs no separator after it.
  const unsigned long long available = body_bytes + (ascii ? 1 : 0);
  unsigned long long needed = 0;
  for (const PlyElement& element : elements) {
    if (element.count == 0) continue;
    if (element.properties.empty()) {
      fail(file, "the header declares " + std::to_string(element.count) + " " +
                     plural_of(element) + " with no properties");
    }
    const unsigned long long each = min_entry_bytes(element, ascii);
    const unsigned long long count = static_cast<unsigned long long>(element.count);
    if (count > (available - std::min(needed, available)) / each) {
      fail(file, "file ends before the " + std::to_string(element.count) + " " +
                     plural_of(element) + " the header declares (at least " +
                     std::to_string(each) + " bytes each; " + std::to_string(body_bytes) +
                     " bytes follow the header; truncated, or a wrong count?)");
    }
    needed += count * each;
  }
}

unsigned char color_byte(double c) {
  return static_cast<unsigned char>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

}  // namespace

Soup read_ply(const std::string& file, std::string_view data, const LoadOptions& /*options*/) {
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
      if (format != Format::kNone) fail_line(file, n, "a second format line");
      if (tokens.size() > 3 || (tokens.size() == 3 && tokens[2] != "1.0" && tokens[2] != "1"))
        fail_line(file, n, "unsupported PLY version (expected 'format <type> 1.0')");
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
      for (const PlyElement& other : elements) {
        if (other.name == element.name)
          fail_line(file, n, "a second '" + element.name + "' element");
      }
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
      for (const PlyProperty& other : elements.back().properties) {
        if (other.name == prop.name) {
          fail_line(file, n, "element '" + elements.back().name + "' has two properties named " +
                                 quoted(prop.name));
        }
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
  check_counts(file, elements, body.size(), format == Format::kAscii);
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

std::string write_ply(const std::string& /*path*/, const Mesh& mesh, const SaveOptions& options) {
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
      append_position_and_normal(out, mesh, v);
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
    if (binary) {
      const int corners = face_size(mesh.F, f);
      put(out, static_cast<unsigned char>(corners));
      for (int k = 0; k < corners; ++k) put(out, static_cast<std::int32_t>(mesh.F(f, k)));
    } else {
      append_counted_face(out, mesh.F, f);
    }
  }
  return out;
}

}  // namespace head_recon::io_detail
