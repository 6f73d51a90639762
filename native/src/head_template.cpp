#include "head_recon/head_template.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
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
namespace fs = std::filesystem;

// Field access that reports problems as "<file>: field '<path>': <problem>".
class FieldReader {
 public:
  explicit FieldReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw InvalidInput(file_ + ": field '" + io_detail::printable(field, 200) + "': " +
                       io_detail::printable(problem, 2000));
  }

  const json& require(const json& object, const std::string& key, const std::string& field) const {
    const auto it = object.find(key);
    if (it == object.end()) fail(field, "missing");
    return *it;
  }

  std::string string(const json& value, const std::string& field) const {
    if (!value.is_string()) fail(field, "expected a string, got " + std::string(value.type_name()));
    return value.get<std::string>();
  }

  int integer(const json& value, const std::string& field) const {
    if (!value.is_number_integer()) {
      fail(field, "expected an integer, got " + std::string(value.type_name()));
    }
    const long long v = value.get<long long>();
    if (v < -1000000000LL || v > 1000000000LL) fail(field, "integer out of range");
    return static_cast<int>(v);
  }

  bool boolean(const json& value, const std::string& field) const {
    if (!value.is_boolean())
      fail(field, "expected true or false, got " + std::string(value.type_name()));
    return value.get<bool>();
  }

  const json& array(const json& value, const std::string& field) const {
    if (!value.is_array()) fail(field, "expected a list, got " + std::string(value.type_name()));
    return value;
  }

  const json& object(const json& value, const std::string& field) const {
    if (!value.is_object())
      fail(field, "expected an object, got " + std::string(value.type_name()));
    return value;
  }

  int vertex(const json& value, const std::string& field, Eigen::Index n_vertices) const {
    const int v = integer(value, field);
    if (v < 0 || v >= n_vertices) {
      fail(field, "vertex id " + std::to_string(v) + " out of range of the mesh (" +
                      std::to_string(n_vertices) + " vertices)");
    }
    return v;
  }

  Eigen::Vector3d vector3(const json& value, const std::string& field) const {
    array(value, field);
    if (value.size() != 3) fail(field, "expected 3 numbers, got " + std::to_string(value.size()));
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) {
      if (!value[k].is_number()) fail(field, "expected 3 numbers");
      p[k] = value[k].get<double>();
    }
    if (!p.allFinite()) fail(field, "not finite");
    return p;
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

std::string point_field(std::size_t i, const std::string& key) {
  return "feature_points[" + std::to_string(i) + "]." + key;
}

// Reads one feature point record; names in mirror/drivers/estimate_from are checked later.
FeaturePoint read_point(const FieldReader& r, const json& record, std::size_t i,
                        Eigen::Index n_vertices) {
  const std::string field = "feature_points[" + std::to_string(i) + "]";
  r.object(record, field);
  FeaturePoint p;
  p.name = r.string(r.require(record, "name", point_field(i, "name")), point_field(i, "name"));
  if (p.name.empty()) r.fail(point_field(i, "name"), "empty name");
  p.index = r.integer(r.require(record, "index", point_field(i, "index")), point_field(i, "index"));
  p.key = r.boolean(r.require(record, "key", point_field(i, "key")), point_field(i, "key"));
  p.vertex = r.vertex(r.require(record, "vertex", point_field(i, "vertex")),
                      point_field(i, "vertex"), n_vertices);
  p.side = r.string(r.require(record, "side", point_field(i, "side")), point_field(i, "side"));
  if (p.side != "left" && p.side != "right" && p.side != "mid") {
    r.fail(point_field(i, "side"),
           "expected \"left\", \"right\" or \"mid\", got \"" + p.side + "\"");
  }
  p.mirror =
      r.string(r.require(record, "mirror", point_field(i, "mirror")), point_field(i, "mirror"));
  if (const auto it = record.find("region"); it != record.end() && !it->is_null()) {
    p.region = r.string(*it, point_field(i, "region"));
  }
  if (const auto it = record.find("ibug68"); it != record.end() && !it->is_null()) {
    p.ibug68 = r.integer(*it, point_field(i, "ibug68"));
    if (p.ibug68 < 0 || p.ibug68 > 67) r.fail(point_field(i, "ibug68"), "expected 0-67 or null");
  }
  p.ibug51 = p.ibug68 >= 17;
  if (const auto it = record.find("ibug51"); it != record.end() && !it->is_null()) {
    p.ibug51 = r.boolean(*it, point_field(i, "ibug51"));
    if (p.ibug51 != (p.ibug68 >= 17)) {
      r.fail(point_field(i, "ibug51"), "disagrees with ibug68 (iBUG-51 is iBUG-68 17-67)");
    }
  }
  const auto drivers = record.find("drivers");
  const bool has_drivers = drivers != record.end() && !drivers->is_null();
  if (p.key && has_drivers) r.fail(point_field(i, "drivers"), "a key point has no drivers (null)");
  if (!p.key) {
    if (!has_drivers) r.fail(point_field(i, "drivers"), "missing for a non-key point");
    r.object(*drivers, point_field(i, "drivers"));
    for (const char* view : {"front", "side"}) {
      const std::string f = point_field(i, std::string("drivers.") + view);
      const json& pair = r.array(r.require(*drivers, view, f), f);
      if (pair.size() != 2) r.fail(f, "expected 2 key point names");
      auto& out = std::string(view) == "front" ? p.front_drivers : p.side_drivers;
      out[0] = r.string(pair[0], f + "[0]");
      out[1] = r.string(pair[1], f + "[1]");
      if (out[0] == out[1]) r.fail(f, "names the same point twice (\"" + out[0] + "\")");
    }
  }
  if (const auto it = record.find("estimate_from"); it != record.end() && !it->is_null()) {
    const std::string f = point_field(i, "estimate_from");
    if (!p.key) r.fail(f, "only key points are estimated (null for a non-key point)");
    for (std::size_t k = 0; k < r.array(*it, f).size(); ++k) {
      p.estimate_from.push_back(r.string((*it)[k], f + "[" + std::to_string(k) + "]"));
    }
  }
  return p;
}

void check_position(const FieldReader& r, const json& record, const std::string& field,
                    const Eigen::Vector3d& actual, double tolerance) {
  const auto it = record.find("position");
  if (it == record.end() || it->is_null()) return;
  const Eigen::Vector3d stored = r.vector3(*it, field);
  if ((stored - actual).norm() > tolerance) {
    std::ostringstream msg;
    msg << "stored position (" << stored.transpose() << ") is not its vertex's position ("
        << actual.transpose() << "); does the JSON belong to this mesh?";
    r.fail(field, msg.str());
  }
}

}  // namespace

int HeadTemplate::index_of(const std::string& name) const {
  const auto it = point_index.find(name);
  if (it == point_index.end()) {
    throw InvalidInput("unknown feature point '" + name + "' (template " + json_path + ")");
  }
  return it->second;
}

Eigen::MatrixXd HeadTemplate::positions() const {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    P.row(static_cast<Eigen::Index>(i)) = points[i].position;
  return P;
}

std::vector<int> LidData::margins() const {
  std::vector<int> all;
  for (const EyeLids* eye : {&left, &right}) {
    all.insert(all.end(), eye->margin_upper.begin(), eye->margin_upper.end());
    all.insert(all.end(), eye->margin_lower.begin(), eye->margin_lower.end());
  }
  return all;
}

std::vector<int> HeadTemplate::key_indices() const {
  std::vector<int> keys;
  for (const FeaturePoint& p : points) {
    if (p.key) keys.push_back(p.index);
  }
  return keys;
}

HeadTemplate load_template(const std::string& dir_or_json) {
  fs::path json_path(dir_or_json);
  std::error_code ec;
  if (fs::is_directory(json_path, ec)) json_path /= "generic_head.json";
  HeadTemplate t;
  t.json_path = json_path.string();
  const FieldReader r(t.json_path);
  const json root = read_json_file(t.json_path, "template file");
  r.object(root, "(top level)");

  const std::string format = r.string(r.require(root, "format", "format"), "format");
  if (format != "head_recon.template") {
    r.fail("format", "expected \"head_recon.template\", got \"" + format + "\"");
  }
  const int version = r.integer(r.require(root, "version", "version"), "version");
  if (version != 1)
    r.fail("version", "unsupported version " + std::to_string(version) + " (expected 1)");
  if (const auto it = root.find("units"); it != root.end() && !it->is_null()) {
    t.units = r.string(*it, "units");
  }

  const std::string mesh_name = r.string(r.require(root, "mesh", "mesh"), "mesh");
  if (mesh_name.empty()) r.fail("mesh", "empty file name");
  const fs::path mesh_path =
      fs::path(mesh_name).is_absolute() ? fs::path(mesh_name) : json_path.parent_path() / mesh_name;
  // The mesh's errors name its path, which comes from the JSON: they are said as the field's
  // (made printable), after the JSON's name.
  try {
    t.mesh = load_mesh(mesh_path.string());
  } catch (const InvalidInput& e) {
    r.fail("mesh", e.what());
  }
  if (t.mesh.is_point_cloud()) r.fail("mesh", mesh_path.string() + " has no faces");
  const Eigen::Index n_vertices = t.mesh.V.rows();
  const double diagonal = (t.mesh.V.colwise().maxCoeff() - t.mesh.V.colwise().minCoeff()).norm();
  const double position_tolerance = 1e-5 * diagonal;

  // Feature points, stored in index order.
  const json& records =
      r.array(r.require(root, "feature_points", "feature_points"), "feature_points");
  if (records.empty()) r.fail("feature_points", "empty");
  t.points.resize(records.size());
  std::vector<bool> filled(records.size(), false);
  std::map<int, std::string> vertex_owner;
  for (std::size_t i = 0; i < records.size(); ++i) {
    FeaturePoint p = read_point(r, records[i], i, n_vertices);
    if (p.index < 0 || p.index >= static_cast<int>(records.size())) {
      r.fail(point_field(i, "index"), "expected 0.." + std::to_string(records.size() - 1) +
                                          ", got " + std::to_string(p.index));
    }
    if (filled[p.index])
      r.fail(point_field(i, "index"), "index " + std::to_string(p.index) + " used twice");
    if (!t.point_index.emplace(p.name, p.index).second) {
      r.fail(point_field(i, "name"), "duplicate feature point name \"" + p.name + "\"");
    }
    if (const auto [it, inserted] = vertex_owner.emplace(p.vertex, p.name); !inserted) {
      r.fail(point_field(i, "vertex"),
             "vertex " + std::to_string(p.vertex) + " already holds \"" + it->second + "\"");
    }
    p.position = t.mesh.V.row(p.vertex).transpose();
    check_position(r, records[i], point_field(i, "position"), p.position, position_tolerance);
    filled[p.index] = true;
    const int index = p.index;
    t.points[index] = std::move(p);
  }

  // Cross references between points.
  auto field_of = [&](const FeaturePoint& p, const std::string& key) {
    for (std::size_t i = 0; i < records.size(); ++i) {
      if (records[i]["name"] == p.name) return point_field(i, key);
    }
    return std::string("feature_points.") + key;
  };
  auto require_key_point = [&](const FeaturePoint& p, const std::string& key,
                               const std::string& name) {
    const auto it = t.point_index.find(name);
    if (it == t.point_index.end())
      r.fail(field_of(p, key), "unknown feature point \"" + name + "\"");
    if (!t.points[it->second].key) r.fail(field_of(p, key), "\"" + name + "\" is not a key point");
  };
  for (const FeaturePoint& p : t.points) {
    const auto mirror = t.point_index.find(p.mirror);
    if (mirror == t.point_index.end()) {
      r.fail(field_of(p, "mirror"), "unknown feature point \"" + p.mirror + "\"");
    }
    if (t.points[mirror->second].mirror != p.name) {
      r.fail(field_of(p, "mirror"),
             "\"" + p.mirror + "\" does not name \"" + p.name + "\" as its mirror");
    }
    if ((p.side == "mid") != (p.mirror == p.name)) {
      r.fail(field_of(p, "mirror"), "midline points (and only they) are their own mirror");
    }
    if (!p.key) {
      for (const std::string& d : p.front_drivers) require_key_point(p, "drivers.front", d);
      for (const std::string& d : p.side_drivers) require_key_point(p, "drivers.side", d);
    }
    std::set<std::string> seen;
    for (const std::string& e : p.estimate_from) {
      require_key_point(p, "estimate_from", e);
      if (e == p.name)
        r.fail(field_of(p, "estimate_from"), "a point cannot be estimated from itself");
      if (!seen.insert(e).second)
        r.fail(field_of(p, "estimate_from"), "\"" + e + "\" listed twice");
    }
    if (!p.estimate_from.empty() && p.estimate_from.size() < 3) {
      r.fail(field_of(p, "estimate_from"), "a similarity needs at least 3 points");
    }
  }

  // Registration landmarks.
  const json& reg = r.array(r.require(root, "registration_landmarks", "registration_landmarks"),
                            "registration_landmarks");
  std::set<std::string> reg_seen;
  for (std::size_t k = 0; k < reg.size(); ++k) {
    const std::string f = "registration_landmarks[" + std::to_string(k) + "]";
    const std::string name = r.string(reg[k], f);
    const auto it = t.point_index.find(name);
    if (it == t.point_index.end()) r.fail(f, "unknown feature point \"" + name + "\"");
    if (!t.points[it->second].key) r.fail(f, "\"" + name + "\" is not a key point");
    if (!reg_seen.insert(name).second) r.fail(f, "\"" + name + "\" listed twice");
    t.registration_landmarks.push_back(name);
  }
  if (t.registration_landmarks.size() < 3) {
    r.fail("registration_landmarks", "at least 3 are needed for a similarity, got " +
                                         std::to_string(t.registration_landmarks.size()));
  }

  // iBUG-68 names: from the points, and checked against the top-level map when present.
  for (const FeaturePoint& p : t.points) {
    if (p.ibug68 < 0) continue;
    if (const auto [it, inserted] = t.ibug68.emplace(p.ibug68, p.name); !inserted) {
      r.fail(field_of(p, "ibug68"),
             "iBUG-68 index " + std::to_string(p.ibug68) + " also used by \"" + it->second + "\"");
    }
  }
  if (const auto it = root.find("ibug68"); it != root.end() && !it->is_null()) {
    r.object(*it, "ibug68");
    if (it->size() != t.ibug68.size()) {
      r.fail("ibug68", "holds " + std::to_string(it->size()) + " entries but " +
                           std::to_string(t.ibug68.size()) +
                           " feature points have an ibug68 index");
    }
    for (const auto& [key, value] : it->items()) {
      const std::string f = "ibug68." + key;
      int index = -1;
      if (!parse_integer(key, index) || index < 0 || index > 67) r.fail(f, "keys must be iBUG-68 indices \"0\"-\"67\"");
      const std::string name = r.string(value, f);
      const auto found = t.ibug68.find(index);
      if (found == t.ibug68.end() || found->second != name) {
        r.fail(f, "\"" + name + "\" disagrees with the feature points' ibug68 fields");
      }
    }
  }

  // Back-of-head points.
  if (const auto it = root.find("back_of_head_points"); it != root.end() && !it->is_null()) {
    r.array(*it, "back_of_head_points");
    for (std::size_t i = 0; i < it->size(); ++i) {
      const std::string f = "back_of_head_points[" + std::to_string(i) + "]";
      const json& record = r.object((*it)[i], f);
      BackPoint b;
      b.name = r.string(r.require(record, "name", f + ".name"), f + ".name");
      b.index = r.integer(r.require(record, "index", f + ".index"), f + ".index");
      if (b.index != static_cast<int>(i)) r.fail(f + ".index", "expected " + std::to_string(i));
      b.vertex = r.vertex(r.require(record, "vertex", f + ".vertex"), f + ".vertex", n_vertices);
      b.reference = r.string(r.require(record, "reference", f + ".reference"), f + ".reference");
      if (!t.has_point(b.reference)) {
        r.fail(f + ".reference", "unknown feature point \"" + b.reference + "\"");
      }
      b.position = t.mesh.V.row(b.vertex).transpose();
      check_position(r, record, f + ".position", b.position, position_tolerance);
      t.back_points.push_back(std::move(b));
    }
  }

  // Vertex groups.
  if (const auto it = root.find("vertex_groups"); it != root.end() && !it->is_null()) {
    r.object(*it, "vertex_groups");
    for (const auto& [name, ids] : it->items()) {
      const std::string f = "vertex_groups." + name;
      std::vector<int>& group = t.vertex_groups[name];
      for (std::size_t k = 0; k < r.array(ids, f).size(); ++k) {
        group.push_back(r.vertex(ids[k], f + "[" + std::to_string(k) + "]", n_vertices));
      }
      std::sort(group.begin(), group.end());
      if (std::adjacent_find(group.begin(), group.end()) != group.end()) {
        r.fail(f, "lists a vertex twice");
      }
    }
  }

  // Vertex mirror map.
  if (const auto it = root.find("vertex_mirror"); it != root.end() && !it->is_null()) {
    r.array(*it, "vertex_mirror");
    if (static_cast<Eigen::Index>(it->size()) != n_vertices) {
      r.fail("vertex_mirror", "expected " + std::to_string(n_vertices) +
                                  " entries (one per vertex), got " + std::to_string(it->size()));
    }
    t.vertex_mirror.resize(n_vertices);
    for (Eigen::Index v = 0; v < n_vertices; ++v) {
      t.vertex_mirror[v] =
          r.vertex((*it)[v], "vertex_mirror[" + std::to_string(v) + "]", n_vertices);
    }
    for (Eigen::Index v = 0; v < n_vertices; ++v) {
      if (t.vertex_mirror[t.vertex_mirror[v]] != v) {
        r.fail("vertex_mirror[" + std::to_string(v) + "]",
               "not an involution (mirror of mirror is not itself)");
      }
    }
  }

  // Lip data (optional, each part on its own).
  auto read_ids = [&](const json& parent, const char* key, const std::string& prefix,
                      std::vector<int>& out) {
    const auto ids = parent.find(key);
    if (ids == parent.end() || ids->is_null()) return;
    const std::string f = prefix + "." + key;
    for (std::size_t k = 0; k < r.array(*ids, f).size(); ++k) {
      out.push_back(r.vertex((*ids)[k], f + "[" + std::to_string(k) + "]", n_vertices));
    }
  };
  auto read_names = [&](const json& parent, const char* key, const std::string& prefix,
                        std::vector<std::string>& out) {
    const auto names = parent.find(key);
    if (names == parent.end() || names->is_null()) return;
    const std::string f = prefix + "." + key;
    for (std::size_t k = 0; k < r.array(*names, f).size(); ++k) {
      const std::string fk = f + "[" + std::to_string(k) + "]";
      const std::string name = r.string((*names)[k], fk);
      if (!t.has_point(name)) r.fail(fk, "unknown feature point \"" + name + "\"");
      out.push_back(name);
    }
  };
  if (const auto it = root.find("lip_contours"); it != root.end() && !it->is_null()) {
    r.object(*it, "lip_contours");
    read_ids(*it, "upper_lip", "lip_contours", t.lips.contour_upper);
    read_ids(*it, "lower_lip", "lip_contours", t.lips.contour_lower);
    read_names(*it, "window_from", "lip_contours", t.lips.window_from);
    if (const auto w = it->find("window"); w != it->end() && !w->is_null()) {
      r.object(*w, "lip_contours.window");
      double* bounds[] = {&t.lips.u_min, &t.lips.u_max, &t.lips.v_min, &t.lips.v_max};
      const char* names[] = {"u_min", "u_max", "v_min", "v_max"};
      for (int k = 0; k < 4; ++k) {
        const std::string f = std::string("lip_contours.window.") + names[k];
        const json& value = r.require(*w, names[k], f);
        if (!value.is_number()) r.fail(f, "expected a number");
        *bounds[k] = value.get<double>();
        if (!std::isfinite(*bounds[k])) r.fail(f, "not finite");
      }
      if (t.lips.u_min > t.lips.u_max || t.lips.v_min > t.lips.v_max) {
        r.fail("lip_contours.window", "empty window (min above max)");
      }
      t.lips.has_window = true;
    }
  }
  if (const auto it = root.find("lip_frames"); it != root.end() && !it->is_null()) {
    r.object(*it, "lip_frames");
    read_names(*it, "upper", "lip_frames", t.lips.frame_upper);
    read_names(*it, "lower", "lip_frames", t.lips.frame_lower);
  }
  if (const auto it = root.find("lip_regions"); it != root.end() && !it->is_null()) {
    r.object(*it, "lip_regions");
    read_ids(*it, "upper_lip", "lip_regions", t.lips.region_upper);
    read_ids(*it, "lower_lip", "lip_regions", t.lips.region_lower);
  }
  // Lid data (optional, each part on its own); no vertex is on both lids of an eye.
  auto read_lids = [&](const char* key, std::vector<int> EyeLids::*upper,
                       std::vector<int> EyeLids::*lower) {
    const auto it = root.find(key);
    if (it == root.end() || it->is_null()) return;
    r.object(*it, key);
    for (const char* eye : {"left", "right"}) {
      const auto lids = it->find(eye);
      if (lids == it->end() || lids->is_null()) continue;
      const std::string f = std::string(key) + "." + eye;
      r.object(*lids, f);
      EyeLids& e = std::string(eye) == "left" ? t.lids.left : t.lids.right;
      read_ids(*lids, "upper_lid", f, e.*upper);
      read_ids(*lids, "lower_lid", f, e.*lower);
      const std::set<int> up((e.*upper).begin(), (e.*upper).end());
      for (int v : e.*lower)
        if (up.count(v)) {
          r.fail(f, "vertex " + std::to_string(v) + " is on the upper and the lower lid");
        }
    }
  };
  read_lids("lid_margins", &EyeLids::margin_upper, &EyeLids::margin_lower);
  read_lids("lid_regions", &EyeLids::region_upper, &EyeLids::region_lower);
  return t;
}

}  // namespace head_recon
