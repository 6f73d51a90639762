#include "head_recon/landmarks.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "head_recon/json_file.h"
#include "head_recon/number_parse.h"
#include "io_text.h"

namespace head_recon {

namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  // The problem may quote the file's names or tokens: never raw bytes.
  throw InvalidInput(path + ": " + io_detail::printable(problem, 2000));
}

std::string read_bytes(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    fail(path, "cannot open the landmark file (it is a directory)");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open the landmark file");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) fail(path, "cannot read the landmark file");
  return bytes.str();
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

Eigen::Vector3d json_point(const std::string& path, const json& value, const std::string& what) {
  if (!value.is_array()) fail(path, what + " is not a list of coordinates");
  for (const json& c : value) {
    if (c.is_null()) fail(path, what + " has null (missing) coordinates");
  }
  if (value.size() == 2) fail(path, what + " is 2D; 3D landmarks [x, y, z] are needed");
  if (value.size() != 3)
    fail(path, what + " has " + std::to_string(value.size()) + " coordinates, expected 3");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    if (!value[k].is_number()) fail(path, what + " has a coordinate that is not a number");
    p[k] = value[k].get<double>();
  }
  if (!p.allFinite()) fail(path, what + " is not finite (NaN or Inf)");
  return p;
}

std::string first_names(const HeadTemplate& t, std::size_t count) {
  std::string names;
  for (std::size_t i = 0; i < t.points.size() && i < count; ++i) {
    names += (i ? ", " : "") + t.points[i].name;
  }
  if (t.points.size() > count) names += ", ...";
  return names;
}

void add_named(const std::string& path, const HeadTemplate& t, Landmarks& out,
               const std::string& name, const Eigen::Vector3d& p) {
  if (!t.has_point(name)) {
    fail(path, "unknown landmark \"" + name + "\"; the template's names are " + first_names(t, 6) +
                   " (" + std::to_string(t.points.size()) + " in all, see " + t.json_path + ")");
  }
  if (!out.points.emplace(name, p).second) fail(path, "landmark \"" + name + "\" is given twice");
}

void add_ibug(const std::string& path, const HeadTemplate& t, Landmarks& out, int ibug,
              const Eigen::Vector3d& p) {
  if (ibug < 0 || ibug > 67)
    fail(path, "iBUG-68 index " + std::to_string(ibug) + " out of range 0-67");
  const auto it = t.ibug68.find(ibug);
  if (it == t.ibug68.end()) {
    fail(path, "the template has no feature point for iBUG-68 point " + std::to_string(ibug));
  }
  if (!out.points.emplace(it->second, p).second) {
    fail(path,
         "iBUG-68 point " + std::to_string(ibug) + " (\"" + it->second + "\") is given twice");
  }
}

// An ordered iBUG list: 68 points (indices 0-67) or the 51 inner ones (17-67).
Landmarks from_ibug_list(const std::string& path, const HeadTemplate& t,
                         const std::vector<Eigen::Vector3d>& rows, const std::string& layout) {
  if (rows.empty()) fail(path, "no landmarks");
  if (rows.size() != 68 && rows.size() != 51) {
    fail(path, "expected 68 (iBUG-68) or 51 (iBUG-51) points, got " + std::to_string(rows.size()));
  }
  Landmarks out;
  const int first = rows.size() == 68 ? 0 : 17;
  for (std::size_t i = 0; i < rows.size(); ++i)
    add_ibug(path, t, out, first + static_cast<int>(i), rows[i]);
  out.source = path + " (" + layout + (rows.size() == 68 ? ", iBUG-68)" : ", iBUG-51)");
  return out;
}

Landmarks from_project_json(const std::string& path, const HeadTemplate& t, const json& root) {
  const auto version = root.find("version");
  if (version == root.end() || !version->is_number_integer() || version->get<long long>() != 1) {
    fail(path, "field 'version' must be 1");
  }
  Landmarks out;
  if (const auto units = root.find("units"); units != root.end() && !units->is_null()) {
    if (!units->is_string()) fail(path, "field 'units' must be a string");
    out.units = units->get<std::string>();
  }
  const auto points = root.find("points");
  if (points == root.end()) fail(path, "field 'points' is missing");
  if (!points->is_object()) fail(path, "field 'points' must be an object {name: [x, y, z]}");
  for (const auto& [name, value] : points->items()) {
    add_named(path, t, out, name, json_point(path, value, "landmark \"" + name + "\""));
  }
  if (out.points.empty()) fail(path, "no landmarks");
  out.source = path + " (head_recon.landmarks)";
  return out;
}

std::vector<Eigen::Vector3d> json_rows(const std::string& path, const json& list,
                                       const std::string& what) {
  if (!list.is_array()) fail(path, what + " is not a list");
  std::vector<Eigen::Vector3d> rows;
  for (std::size_t i = 0; i < list.size(); ++i) {
    rows.push_back(json_point(path, list[i], "point " + std::to_string(i)));
  }
  return rows;
}

// The iBUG-68 parts in index order, under the label names menpo's labellers give them
// (menpo names sides from the image: its "left" eye, points 36-41, is the subject's right).
struct IbugPart {
  std::vector<std::string> names;
  int size;
};
const std::vector<IbugPart>& ibug_parts() {
  static const std::vector<IbugPart> parts = {
      {{"jaw", "chin"}, 17},         {{"left_eyebrow", "leyebrow"}, 5}, {{"right_eyebrow", "reyebrow"}, 5},
      {{"nose"}, 9},                 {{"left_eye", "leye"}, 6},         {{"right_eye", "reye"}, 6},
      {{"mouth"}, 20}};
  return parts;
}

// A menpo group's points in iBUG order: a file may list its parts in another order (James's
// has chin, eyes, left brow, nose, right brow, mouth) and say so in its labels' masks.
// Without labels, or with labels that name no iBUG part, the points are taken as listed.
std::vector<Eigen::Vector3d> in_ibug_order(const std::string& path, const std::vector<Eigen::Vector3d>& rows,
                                           const json* labels) {
  if (!labels || !labels->is_array() || labels->empty()) return rows;
  std::map<std::string, std::vector<int>> masks;
  for (const json& label : *labels) {
    if (!label.is_object() || !label.contains("label") || !label["label"].is_string() || !label.contains("mask") ||
        !label["mask"].is_array())
      fail(path, "menpo label without a 'label' name and a 'mask' list");
    std::vector<int> mask;
    for (const json& i : label["mask"]) {
      if (!i.is_number_integer() || i.get<long long>() < 0 || i.get<long long>() >= static_cast<long long>(rows.size()))
        fail(path, "menpo label '" + label["label"].get<std::string>() + "' has a mask index outside the " +
                       std::to_string(rows.size()) + " points");
      mask.push_back(i.get<int>());
    }
    masks[label["label"].get<std::string>()] = mask;
  }
  std::vector<int> order;
  int named = 0;
  for (const IbugPart& part : ibug_parts()) {
    const auto found = std::find_if(part.names.begin(), part.names.end(),
                                    [&](const std::string& n) { return masks.count(n) > 0; });
    if (found == part.names.end()) continue;
    ++named;
    const std::vector<int>& mask = masks.at(*found);
    if (static_cast<int>(mask.size()) != part.size)
      fail(path, "menpo label '" + *found + "' has " + std::to_string(mask.size()) + " points; the iBUG part has " +
                     std::to_string(part.size));
    order.insert(order.end(), mask.begin(), mask.end());
  }
  if (named == 0) return rows;
  const bool inner = rows.size() == 51 && named == static_cast<int>(ibug_parts().size()) - 1 && !masks.count("jaw") &&
                     !masks.count("chin");
  if (!(named == static_cast<int>(ibug_parts().size()) || inner) || order.size() != rows.size())
    fail(path, "menpo labels name " + std::to_string(named) +
                   " of the iBUG parts (jaw, eyebrows, nose, eyes, mouth); give all of them, or none");
  std::vector<char> seen(rows.size(), 0);
  std::vector<Eigen::Vector3d> ordered;
  for (int i : order) {
    if (seen[static_cast<std::size_t>(i)]++) fail(path, "menpo labels give point " + std::to_string(i) + " twice");
    ordered.push_back(rows[static_cast<std::size_t>(i)]);
  }
  return ordered;
}

Landmarks from_menpo(const std::string& path, const HeadTemplate& t, const json& root) {
  if (const auto lm = root.find("landmarks"); lm != root.end()) {  // version 2
    if (!lm->is_object() || !lm->contains("points"))
      fail(path, "menpo 'landmarks' has no 'points'");
    const auto labels = root.find("labels");
    return from_ibug_list(path, t,
                          in_ibug_order(path, json_rows(path, (*lm)["points"], "landmarks.points"),
                                        labels == root.end() ? nullptr : &*labels),
                          "menpo ljson");
  }
  const auto groups = root.find("groups");
  if (groups == root.end())
    fail(path, "neither 'landmarks' nor 'groups': not a menpo landmark file");
  std::vector<Eigen::Vector3d> rows;
  if (groups->is_array()) {  // version 1: the groups' points concatenated
    for (const json& group : *groups) {
      if (!group.is_object() || !group.contains("landmarks") || !group["landmarks"].is_array()) {
        fail(path, "menpo group without a 'landmarks' list");
      }
      for (const json& landmark : group["landmarks"]) {
        if (!landmark.is_object() || !landmark.contains("point"))
          fail(path, "menpo landmark without 'point'");
        rows.push_back(json_point(path, landmark["point"], "point " + std::to_string(rows.size())));
      }
    }
    return from_ibug_list(path, t, rows, "menpo ljson");
  }
  if (!groups->is_object()) fail(path, "menpo 'groups' must be a list or an object");
  std::vector<std::string> candidates;
  for (const auto& [name, group] : groups->items()) {  // version 3: pick the iBUG group
    const json* points = nullptr;
    if (group.is_object() && group.contains("landmarks") && group["landmarks"].is_object() &&
        group["landmarks"].contains("points")) {
      points = &group["landmarks"]["points"];
    }
    if (points && points->is_array() && (points->size() == 68 || points->size() == 51)) {
      candidates.push_back(name);
      rows = in_ibug_order(path, json_rows(path, *points, "groups." + name + ".landmarks.points"),
                           group.contains("labels") ? &group["labels"] : nullptr);
    }
  }
  if (candidates.size() != 1) {
    fail(path, "expected exactly one menpo group with 68 or 51 points, found " +
                   std::to_string(candidates.size()));
  }
  return from_ibug_list(path, t, rows, "menpo ljson group " + candidates.front());
}

Landmarks load_json(const std::string& path, const HeadTemplate& t, bool ljson) {
  const json root = read_json_file(path, "landmark file");
  if (root.is_array()) {
    if (ljson) fail(path, "a menpo .ljson file holds an object, not a list");
    return from_ibug_list(path, t, json_rows(path, root, "the list"), "JSON list");
  }
  if (!root.is_object()) fail(path, "expected a JSON object or a list of [x, y, z]");
  if (const auto format = root.find("format"); format != root.end()) {
    if (!format->is_string() || format->get<std::string>() != "head_recon.landmarks") {
      fail(path, "field 'format' must be \"head_recon.landmarks\"");
    }
    return from_project_json(path, t, root);
  }
  if (root.contains("landmarks") || root.contains("groups")) return from_menpo(path, t, root);
  fail(path, "not a landmark file (no 'format', 'landmarks' or 'groups' field)");
}

// NumPy .npy: magic, version, header length, a Python dict literal, then the data.
Landmarks load_npy(const std::string& path, const HeadTemplate& t) {
  const std::string bytes = read_bytes(path);
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    fail(path, "not a NumPy .npy file");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_length = 0, data_offset = 0;
  auto byte = [&](std::size_t i) {
    return static_cast<std::size_t>(static_cast<unsigned char>(bytes[i]));
  };
  if (major == 1) {
    header_length = byte(8) | (byte(9) << 8);
    data_offset = 10 + header_length;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) fail(path, "truncated .npy header");
    header_length = byte(8) | (byte(9) << 8) | (byte(10) << 16) | (byte(11) << 24);
    data_offset = 12 + header_length;
  } else {
    fail(path, "unsupported .npy version " + std::to_string(major));
  }
  if (data_offset > bytes.size()) fail(path, "truncated .npy header");
  const std::string header = bytes.substr(data_offset - header_length, header_length);

  auto value_after = [&](const std::string& key) {
    const std::size_t k = header.find("'" + key + "'");
    if (k == std::string::npos) fail(path, ".npy header has no '" + key + "'");
    const std::size_t colon = header.find(':', k);
    if (colon == std::string::npos) fail(path, "malformed .npy header");
    std::size_t v = colon + 1;
    while (v < header.size() && header[v] == ' ') ++v;
    return v;
  };
  std::size_t v = value_after("descr");
  if (v >= header.size() || (header[v] != '\'' && header[v] != '"'))
    fail(path, "malformed .npy descr");
  const std::size_t descr_end = header.find(header[v], v + 1);
  if (descr_end == std::string::npos) fail(path, "malformed .npy descr");
  const std::string descr = header.substr(v + 1, descr_end - v - 1);
  std::size_t item_size = 0;
  if (descr == "<f8") {
    item_size = 8;
  } else if (descr == "<f4") {
    item_size = 4;
  } else {
    fail(path, "unsupported .npy dtype '" + descr +
                   "' (expected little-endian float32 '<f4' or float64 '<f8')");
  }
  v = value_after("fortran_order");
  bool fortran = false;
  if (header.compare(v, 4, "True") == 0) {
    fortran = true;
  } else if (header.compare(v, 5, "False") != 0) {
    fail(path, "malformed .npy fortran_order");
  }
  v = value_after("shape");
  if (v >= header.size() || header[v] != '(') fail(path, "malformed .npy shape");
  const std::size_t shape_end = header.find(')', v);
  if (shape_end == std::string::npos) fail(path, "malformed .npy shape");
  std::vector<long long> shape;
  std::stringstream dims(header.substr(v + 1, shape_end - v - 1));
  for (std::string dim; std::getline(dims, dim, ',');) {
    dim.erase(
        std::remove_if(dim.begin(), dim.end(), [](unsigned char c) { return std::isspace(c); }),
        dim.end());
    if (dim.empty()) continue;
    long long n = -1;
    if (!parse_integer(dim, n) || n < 0) fail(path, "malformed .npy shape");
    shape.push_back(n);
  }
  if (shape.size() != 2 || shape[1] != 3) {
    std::string s;
    for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
    fail(path, "expected an array of shape (68, 3) or (51, 3), got (" + s + ")");
  }
  const std::size_t n = static_cast<std::size_t>(shape[0]);
  if (n != 68 && n != 51 && n != 0) {
    fail(path, "expected 68 (iBUG-68) or 51 (iBUG-51) points, got " + std::to_string(n));
  }
  if (bytes.size() - data_offset < n * 3 * item_size) fail(path, "truncated .npy data");
  std::vector<Eigen::Vector3d> rows(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      const std::size_t element = fortran ? k * n + i : i * 3 + k;
      const char* at = bytes.data() + data_offset + element * item_size;
      if (item_size == 8) {
        double d;
        std::memcpy(&d, at, 8);
        rows[i][static_cast<Eigen::Index>(k)] = d;
      } else {
        float f;
        std::memcpy(&f, at, 4);
        rows[i][static_cast<Eigen::Index>(k)] = f;
      }
    }
    if (!rows[i].allFinite())
      fail(path, "point " + std::to_string(i) + " is not finite (NaN or Inf)");
  }
  return from_ibug_list(path, t, rows, "npy");
}

Landmarks load_csv(const std::string& path, const HeadTemplate& t) {
  std::istringstream in(read_bytes(path));
  std::vector<Eigen::Vector3d> ordered;
  Landmarks labelled;
  int columns = 0;
  bool seen_row = false;
  std::size_t line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (const std::size_t hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::vector<std::string> tokens;
    std::string token;
    for (const char c : line) {
      if (c == ',' || c == ';' || std::isspace(static_cast<unsigned char>(c))) {
        if (!token.empty()) tokens.push_back(std::move(token));
        token.clear();
      } else {
        token += c;
      }
    }
    if (!token.empty()) tokens.push_back(std::move(token));
    if (tokens.empty()) continue;
    const std::string where = "line " + std::to_string(line_number);
    if (tokens.size() != 3 && tokens.size() != 4) {
      fail(path, where + ": expected 'x, y, z' or 'label, x, y, z', got " +
                     std::to_string(tokens.size()) + " fields");
    }
    Eigen::Vector3d p;
    bool numeric = true;
    for (int k = 0; k < 3; ++k)
      numeric = numeric && parse_double(tokens[tokens.size() - 3 + k], p[k]);
    if (!numeric) {
      if (!seen_row && columns == 0) {  // the header line
        columns = -1;
        continue;
      }
      fail(path, where + ": coordinates are not numbers");
    }
    if (columns > 0 && static_cast<int>(tokens.size()) != columns) {
      fail(path, where + ": " + std::to_string(tokens.size()) + " fields, earlier lines have " +
                     std::to_string(columns));
    }
    columns = static_cast<int>(tokens.size());
    seen_row = true;
    if (!p.allFinite()) fail(path, where + ": not finite (NaN or Inf)");
    if (columns == 3) {
      ordered.push_back(p);
    } else {
      int ibug = -1;
      if (parse_integer(tokens[0], ibug)) {
        add_ibug(path, t, labelled, ibug, p);
      } else {
        add_named(path, t, labelled, tokens[0], p);
      }
    }
  }
  if (!seen_row) fail(path, "no landmarks");
  if (columns == 3) return from_ibug_list(path, t, ordered, "CSV");
  labelled.source = path + " (CSV, labelled)";
  return labelled;
}

// Two different landmarks at one position mean a mislabelled or duplicated row, unless
// they are a pair that meets on a closed mouth or shut eye.
void reject_coincident(const std::string& path, const Landmarks& landmarks, const HeadTemplate& t) {
  Eigen::AlignedBox3d box;
  for (const auto& [name, p] : landmarks.points) box.extend(p);
  const double tolerance = 1e-9 * box.diagonal().norm();
  const auto pairs = meeting_pairs(t);
  for (auto a = landmarks.points.begin(); a != landmarks.points.end(); ++a) {
    for (auto b = std::next(a); b != landmarks.points.end(); ++b) {
      if ((a->second - b->second).norm() <= tolerance && !pairs.count({a->first, b->first})) {
        fail(path,
             "landmarks \"" + a->first + "\" and \"" + b->first + "\" are at the same position");
      }
    }
  }
}

// Whether the points (columns of a 3 by n matrix) determine a 3D similarity: they do not
// coincide and are not all on one line.
bool spread_enough(const Eigen::Matrix3Xd& points) {
  const Eigen::Matrix3Xd centred = points.colwise() - points.rowwise().mean();
  const Eigen::Vector3d sigma = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
  return sigma[0] > 0 && sigma[1] > 1e-9 * sigma[0];
}

}  // namespace

std::set<std::pair<std::string, std::string>> meeting_pairs(const HeadTemplate& t) {
  static const int kPairs[][2] = {{61, 67}, {62, 66}, {63, 65}, {48, 60}, {54, 64},
                                  {37, 41}, {38, 40}, {43, 47}, {44, 46}};
  std::set<std::pair<std::string, std::string>> pairs;
  for (const auto& pair : kPairs) {
    const auto a = t.ibug68.find(pair[0]), b = t.ibug68.find(pair[1]);
    if (a == t.ibug68.end() || b == t.ibug68.end()) continue;
    pairs.insert({a->second, b->second});
    pairs.insert({b->second, a->second});
  }
  return pairs;
}


Landmarks load_landmarks(const std::string& path, const HeadTemplate& t) {
  const std::string ext = lower_extension(path);
  Landmarks out;
  if (ext == ".json" || ext == ".ljson") {
    out = load_json(path, t, ext == ".ljson");
  } else if (ext == ".npy") {
    out = load_npy(path, t);
  } else if (ext == ".csv" || ext == ".txt") {
    out = load_csv(path, t);
  } else {
    fail(path, "unsupported landmark file extension '" + ext +
                   "' (expected .json, .ljson, .npy, .csv or .txt)");
  }
  if (out.points.empty()) fail(path, "no landmarks");
  reject_coincident(path, out, t);
  return out;
}

void save_landmarks(const std::string& path, const Landmarks& landmarks) {
  json points = json::object();
  for (const auto& [name, p] : landmarks.points) {
    if (!p.allFinite()) fail(path, "landmark \"" + name + "\" is not finite (NaN or Inf)");
    points[name] = {p.x(), p.y(), p.z()};
  }
  const json root = {{"format", "head_recon.landmarks"},
                     {"version", 1},
                     {"units", landmarks.units},
                     {"points", points}};
  write_file_atomically(path, root.dump(2) + '\n');
}

Landmarks complete_key_points(const Landmarks& landmarks, const HeadTemplate& t) {
  const std::string what =
      "complete_key_points" + (landmarks.source.empty() ? "" : " (" + landmarks.source + ")");
  for (const auto& [name, p] : landmarks.points) {
    if (!t.has_point(name))
      throw InvalidInput(what + ": unknown landmark \"" + io_detail::printable(name, 40) + "\"");
  }
  Landmarks out = landmarks;
  std::vector<std::string> problems;
  for (const FeaturePoint& point : t.points) {
    if (!point.key || landmarks.points.count(point.name)) continue;
    if (point.estimate_from.empty()) {
      problems.push_back(point.name + " (given by no landmark and not estimable)");
      continue;
    }
    std::vector<std::string> absent;
    for (const std::string& source : point.estimate_from) {
      if (!landmarks.points.count(source)) absent.push_back(source);
    }
    if (!absent.empty()) {
      std::string list;
      for (const std::string& a : absent) list += (list.empty() ? "" : ", ") + a;
      problems.push_back(point.name + " (estimated from points not given: " + list + ")");
      continue;
    }
    const auto n = static_cast<Eigen::Index>(point.estimate_from.size());
    Eigen::Matrix3Xd from(3, n), to(3, n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const std::string& source = point.estimate_from[static_cast<std::size_t>(k)];
      from.col(k) = t.points[static_cast<std::size_t>(t.index_of(source))].position;
      to.col(k) = landmarks.points.at(source);
    }
    if (!spread_enough(from) || !spread_enough(to)) {
      problems.push_back(point.name + " (its estimate_from points coincide or are collinear)");
      continue;
    }
    const Eigen::Matrix4d similarity = Eigen::umeyama(from, to, true);
    const Eigen::Vector3d estimate =
        similarity.topLeftCorner<3, 3>() * point.position + similarity.topRightCorner<3, 1>();
    if (!estimate.allFinite()) {
      problems.push_back(point.name + " (the similarity is not finite)");
      continue;
    }
    out.points[point.name] = estimate;
    out.estimated.push_back(point.name);
  }
  if (!problems.empty()) {
    std::string list;
    for (const std::string& p : problems) list += (list.empty() ? "" : "; ") + p;
    throw InvalidInput(what + ": missing key points: " + list);
  }
  return out;
}

namespace {

// The best similarity taking the points P onto the template's T (both n by 3, matched by
// row), restricted to a rotation (reflect = false) or to a reflection (true): its scale and
// its RMS residual in template units.
struct SimilarityFit {
  double scale = 0;
  double rms = 0;
};

SimilarityFit fit_similarity(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& T, bool reflect) {
  const Eigen::MatrixX3d Pc = P.rowwise() - P.colwise().mean();
  const Eigen::MatrixX3d Tc = T.rowwise() - T.colwise().mean();
  const Eigen::Matrix3d cross = Tc.transpose() * Pc;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double d = (svd.matrixU().determinant() * svd.matrixV().determinant()) < 0 ? -1.0 : 1.0;
  Eigen::Vector3d D(1, 1, reflect ? -d : d);
  const Eigen::Matrix3d R = svd.matrixU() * D.asDiagonal() * svd.matrixV().transpose();
  const double variance = Pc.squaredNorm();
  SimilarityFit fit;
  fit.scale = variance > 0 ? svd.singularValues().dot(D) / variance : 0;
  if (fit.scale < 0) fit.scale = 0;
  const Eigen::MatrixX3d residual = Tc - fit.scale * Pc * R.transpose();
  fit.rms = std::sqrt(residual.squaredNorm() / static_cast<double>(P.rows()));
  return fit;
}

std::string percent(double fraction) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(fraction < 0.01 ? 2 : 1);
  s << 100 * fraction << "%";
  return s.str();
}

std::string length(double x) {
  std::ostringstream s;
  s.precision(3);
  s << x;
  return s.str();
}

}  // namespace

void check_landmark_layout(const Landmarks& landmarks, const HeadTemplate& t,
                           const LandmarkChecks& checks) {
  const std::string what = landmarks.source.empty() ? "landmarks" : landmarks.source;
  std::vector<std::string> names;
  for (const auto& [name, p] : landmarks.points) {
    if (t.has_point(name)) names.push_back(name);
  }
  const auto n = static_cast<Eigen::Index>(names.size());
  if (n < 3) return;  // too few to judge; the registration says what is missing
  Eigen::MatrixX3d P(n, 3), T(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    P.row(i) = landmarks.points.at(names[static_cast<size_t>(i)]).transpose();
    T.row(i) = t.points[static_cast<size_t>(t.index_of(names[static_cast<size_t>(i)]))].position.transpose();
  }
  const double face = (T.colwise().maxCoeff() - T.colwise().minCoeff()).norm();
  if (!(face > 0)) return;
  const SimilarityFit proper = fit_similarity(P, T, false);
  if (!(proper.scale > 0)) {
    throw InvalidInput(what + ": the landmarks are all at one point");
  }
  // Handedness: a mirrored file (left and right swapped) matches the template far better
  // through a reflection than through any rotation. Coplanar points (fewer than 4 or on one
  // plane) match both ways equally and are not judged.
  if (n >= 4) {
    const SimilarityFit mirrored = fit_similarity(P, T, true);
    if (proper.rms > checks.noise_fraction * face &&
        mirrored.rms < checks.mirror_ratio * proper.rms) {
      throw InvalidInput(what + ": the landmarks are mirrored (left and right swapped: RMS " +
                         percent(mirrored.rms / face) + " of the face size when mirrored, " +
                         percent(proper.rms / face) +
                         " as given); check that '_left' names the subject's own left");
    }
  }
  // Near-coincident points: far closer than on the template, except the pairs that meet on
  // a closed mouth or a shut eye.
  const auto pairs = meeting_pairs(t);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const std::string& a = names[static_cast<size_t>(i)];
      const std::string& b = names[static_cast<size_t>(j)];
      if (pairs.count({a, b})) continue;
      const double on_template = (T.row(i) - T.row(j)).norm();
      const double given = proper.scale * (P.row(i) - P.row(j)).norm();
      if (given < checks.min_separation_fraction * on_template) {
        throw InvalidInput(what + ": landmarks \"" + a + "\" and \"" + b + "\" are " +
                           length((P.row(i) - P.row(j)).norm()) + " apart, " +
                           percent(given / on_template) + " of their distance on the template (" +
                           length(on_template / proper.scale) +
                           " at this scale); one of them is misplaced or duplicated");
      }
    }
  }
  if (proper.rms > checks.max_rms_fraction * face) {
    throw InvalidInput(what + ": the landmarks do not match the template's layout (RMS " +
                       percent(proper.rms / face) + " of the face size after the best similarity, "
                       "at most " + percent(checks.max_rms_fraction) +
                       " expected); check the landmark order and names");
  }
}

}  // namespace head_recon
