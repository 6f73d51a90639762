#include "head_recon/head_template.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "helpers/meshes.h"

namespace head_recon {
namespace {

using nlohmann::json;

const std::string kTemplateDir = HEAD_RECON_SOURCE_DIR "/blend_templates";

json read_template_json() {
  std::ifstream in(kTemplateDir + "/generic_head.json");
  return json::parse(in);
}

const HeadTemplate& generic() {
  static const HeadTemplate t = load_template(kTemplateDir);
  return t;
}

// Writes an edited copy of the real template JSON whose mesh field points at the real OBJ.
std::string write_edited(const std::function<void(json&)>& edit) {
  json j = read_template_json();
  j["mesh"] = kTemplateDir + "/generic_head.obj";
  edit(j);
  return test::write_text(".json", j.dump());
}

// The message of the InvalidInput that loading the edited template throws ("" if none).
std::string load_error(const std::function<void(json&)>& edit) {
  const std::string path = write_edited(edit);
  try {
    load_template(path);
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos)
        << "message does not name the file: " << message;
    return message;
  }
  return "";
}

int index_in_json(const json& j, const std::string& name) {
  for (std::size_t i = 0; i < j["feature_points"].size(); ++i) {
    if (j["feature_points"][i]["name"] == name) return static_cast<int>(i);
  }
  return -1;
}

TEST(HeadTemplate, LoadsTheGenericHeadWithTheCountsItDeclares) {
  const json j = read_template_json();
  const HeadTemplate& t = generic();
  EXPECT_EQ(t.mesh.V.rows(), j["counts"]["vertices"].get<int>());
  EXPECT_EQ(t.mesh.F.rows(), j["counts"]["faces"].get<int>());
  EXPECT_EQ(static_cast<int>(t.points.size()), j["counts"]["feature_points"].get<int>());
  EXPECT_EQ(static_cast<int>(t.key_indices().size()), j["counts"]["key_points"].get<int>());
  EXPECT_EQ(static_cast<int>(t.registration_landmarks.size()),
            j["counts"]["registration_landmarks"].get<int>());
  EXPECT_EQ(static_cast<int>(t.back_points.size()), j["counts"]["back_of_head_points"].get<int>());
  EXPECT_EQ(t.ibug68.size(), 68u);
  EXPECT_EQ(t.vertex_mirror.size(), t.mesh.V.rows());
  EXPECT_EQ(t.units, "m");
  for (const auto& [group, ids] : j["vertex_groups"].items()) {
    ASSERT_TRUE(t.vertex_groups.count(group)) << group;
    EXPECT_EQ(t.vertex_groups.at(group).size(), ids.size()) << group;
  }
}

TEST(HeadTemplate, PointsAreOnTheirVerticesInIndexOrder) {
  const HeadTemplate& t = generic();
  const Eigen::MatrixXd P = t.positions();
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const FeaturePoint& p = t.points[i];
    EXPECT_EQ(p.index, static_cast<int>(i));
    EXPECT_EQ(t.index_of(p.name), p.index);
    EXPECT_EQ(P.row(p.index), t.mesh.V.row(p.vertex));
    if (p.key) {
      EXPECT_TRUE(p.front_drivers[0].empty());
    } else {
      for (const std::string& d :
           {p.front_drivers[0], p.front_drivers[1], p.side_drivers[0], p.side_drivers[1]}) {
        EXPECT_TRUE(t.points[t.index_of(d)].key) << p.name << " driven by " << d;
      }
    }
    EXPECT_EQ(p.ibug51, p.ibug68 >= 17);
  }
  EXPECT_THROW(t.index_of("no_such_point"), InvalidInput);
}

TEST(HeadTemplate, MirrorPointsAndVerticesAreReflectionsAcrossXZero) {
  const HeadTemplate& t = generic();
  for (const FeaturePoint& p : t.points) {
    const FeaturePoint& m = t.points[t.index_of(p.mirror)];
    EXPECT_EQ(t.points[t.index_of(m.mirror)].name, p.name);
    EXPECT_EQ(m.vertex, t.vertex_mirror[p.vertex]) << p.name;
    EXPECT_NEAR(m.position.x(), -p.position.x(), 1e-9) << p.name;
    EXPECT_NEAR(m.position.y(), p.position.y(), 1e-9) << p.name;
    EXPECT_NEAR(m.position.z(), p.position.z(), 1e-9) << p.name;
  }
}

TEST(HeadTemplate, IbugNamesAgreeWithThePointRecords) {
  const HeadTemplate& t = generic();
  for (const auto& [ibug, name] : t.ibug68) EXPECT_EQ(t.points[t.index_of(name)].ibug68, ibug);
  const std::string path = write_edited([](json& j) { j.erase("ibug68"); });
  EXPECT_EQ(load_template(path).ibug68, t.ibug68);  // rebuilt from the records
}

TEST(HeadTemplate, AcceptsAJsonPathAndOptionalFieldsAbsent) {
  const std::string path = write_edited([](json& j) {
    for (const char* field :
         {"back_of_head_points", "vertex_mirror", "lip_contours", "lip_frames", "lip_regions",
          "lid_margins", "lid_regions", "vertex_groups", "units", "counts", "grid",
          "mirror_pairs"}) {
      j.erase(field);
    }
  });
  const HeadTemplate t = load_template(path);
  EXPECT_EQ(t.json_path, path);
  EXPECT_EQ(t.points.size(), generic().points.size());
  EXPECT_TRUE(t.back_points.empty());
  EXPECT_EQ(t.vertex_mirror.size(), 0);
  EXPECT_TRUE(t.lips.contour_upper.empty());
  EXPECT_TRUE(t.lips.frame_upper.empty());
  EXPECT_FALSE(t.lips.has_window);
  EXPECT_TRUE(t.lids.margins().empty());
  EXPECT_TRUE(t.lids.left.region_upper.empty());
}

TEST(HeadTemplate, ReadsLidDataAsStored) {
  const json j = read_template_json();
  const HeadTemplate& t = generic();
  ASSERT_TRUE(j.contains("lid_margins") && j.contains("lid_regions"));
  for (const char* eye : {"left", "right"}) {
    const EyeLids& e = std::string(eye) == "left" ? t.lids.left : t.lids.right;
    EXPECT_EQ(e.margin_upper, j["lid_margins"][eye]["upper_lid"].get<std::vector<int>>()) << eye;
    EXPECT_EQ(e.margin_lower, j["lid_margins"][eye]["lower_lid"].get<std::vector<int>>()) << eye;
    EXPECT_EQ(e.region_upper, j["lid_regions"][eye]["upper_lid"].get<std::vector<int>>()) << eye;
    EXPECT_EQ(e.region_lower, j["lid_regions"][eye]["lower_lid"].get<std::vector<int>>()) << eye;
    // The generic's eyes are open: every margin has vertices, on its eye's side, paired
    // upper above lower, each in its own lid region.
    ASSERT_FALSE(e.margin_upper.empty());
    ASSERT_EQ(e.margin_upper.size(), e.margin_lower.size());
    const std::set<int> upper(e.region_upper.begin(), e.region_upper.end());
    const std::set<int> lower(e.region_lower.begin(), e.region_lower.end());
    for (size_t i = 0; i < e.margin_upper.size(); ++i) {
      const int up = e.margin_upper[i], down = e.margin_lower[i];
      EXPECT_EQ(t.mesh.V(up, 0) > 0, std::string(eye) == "left");
      EXPECT_GT(t.mesh.V(up, 1), t.mesh.V(down, 1) + 0.003);
      EXPECT_TRUE(upper.count(up)) << up;
      EXPECT_TRUE(lower.count(down)) << down;
    }
  }
  EXPECT_EQ(t.lids.margins().size(),
            2 * (t.lids.left.margin_upper.size() + t.lids.right.margin_upper.size()));
  const int lid_point = t.index_of("upper_lid_inner_left");
  EXPECT_EQ(t.points[static_cast<std::size_t>(lid_point)].region, "eyelids");

  const std::string path = write_edited([](json& j) {
    j["lid_margins"] = {{"left", {{"upper_lid", {5, 6}}, {"lower_lid", {7}}}}};
    j["lid_regions"] = {{"right", {{"lower_lid", {1, 2}}}}};
  });
  const HeadTemplate e = load_template(path);
  EXPECT_EQ(e.lids.left.margin_upper, (std::vector<int>{5, 6}));
  EXPECT_EQ(e.lids.left.margin_lower, (std::vector<int>{7}));
  EXPECT_TRUE(e.lids.right.margin_upper.empty());
  EXPECT_EQ(e.lids.margins(), (std::vector<int>{5, 6, 7}));
  EXPECT_TRUE(e.lids.left.region_lower.empty());
  EXPECT_EQ(e.lids.right.region_lower, (std::vector<int>{1, 2}));
}

TEST(HeadTemplate, ReadsLipDataAsStored) {
  const json j = read_template_json();
  const HeadTemplate& t = generic();
  if (j.contains("lip_contours")) {
    EXPECT_EQ(t.lips.contour_upper, j["lip_contours"]["upper_lip"].get<std::vector<int>>());
    EXPECT_EQ(t.lips.contour_lower, j["lip_contours"]["lower_lip"].get<std::vector<int>>());
  }
  if (j.contains("lip_frames")) {
    EXPECT_EQ(t.lips.frame_upper, j["lip_frames"]["upper"].get<std::vector<std::string>>());
    EXPECT_EQ(t.lips.frame_lower, j["lip_frames"]["lower"].get<std::vector<std::string>>());
  }
  const std::string path = write_edited([](json& j) {
    j["lip_contours"] = {
        {"upper_lip", {5, 6, 7}},
        {"lower_lip", {8, 9}},
        {"window", {{"u_min", -0.5}, {"u_max", 0.5}, {"v_min", -0.1}, {"v_max", 0.0}}},
        {"window_from", {"chin", "nose_tip"}}};
    j["lip_frames"] = {{"upper", {"nose_tip", "chin"}}, {"lower", {"chin"}}};
    j["lip_regions"] = {{"upper_lip", {1, 2}}, {"lower_lip", {3}}};
  });
  const HeadTemplate e = load_template(path);
  EXPECT_EQ(e.lips.contour_upper, (std::vector<int>{5, 6, 7}));
  EXPECT_EQ(e.lips.contour_lower, (std::vector<int>{8, 9}));
  EXPECT_TRUE(e.lips.has_window);
  EXPECT_EQ(e.lips.u_min, -0.5);
  EXPECT_EQ(e.lips.v_max, 0.0);
  EXPECT_EQ(e.lips.window_from, (std::vector<std::string>{"chin", "nose_tip"}));
  EXPECT_EQ(e.lips.frame_upper, (std::vector<std::string>{"nose_tip", "chin"}));
  EXPECT_EQ(e.lips.region_upper, (std::vector<int>{1, 2}));
  EXPECT_EQ(e.lips.region_lower, (std::vector<int>{3}));
}

TEST(HeadTemplate, EveryProblemNamesTheField) {
  struct Case {
    std::string field;
    std::function<void(json&)> edit;
  };
  const json original = read_template_json();
  const int nose_tip = index_in_json(original, "nose_tip");
  const int non_key = index_in_json(original, "jaw_contour_7_left");
  ASSERT_GE(nose_tip, 0);
  ASSERT_GE(non_key, 0);
  const std::string nk = "feature_points[" + std::to_string(non_key) + "]";
  const std::string nt = "feature_points[" + std::to_string(nose_tip) + "]";
  const std::vector<Case> cases = {
      {"'format'", [](json& j) { j["format"] = "something.else"; }},
      {"'version'", [](json& j) { j["version"] = 2; }},
      {"'mesh'", [](json& j) { j.erase("mesh"); }},
      {"'feature_points'", [](json& j) { j["feature_points"] = "none"; }},
      {"'registration_landmarks'", [](json& j) { j.erase("registration_landmarks"); }},
      {nt + ".vertex'", [&](json& j) { j["feature_points"][nose_tip]["vertex"] = 1000000; }},
      {nt + ".vertex'", [&](json& j) { j["feature_points"][nose_tip]["vertex"] = -1; }},
      {nt + ".vertex'", [&](json& j) { j["feature_points"][nose_tip]["vertex"] = "12"; }},
      {nt + ".key'", [&](json& j) { j["feature_points"][nose_tip]["key"] = 1; }},
      {nt + ".name'", [&](json& j) { j["feature_points"][nose_tip].erase("name"); }},
      {".name'", [&](json& j) { j["feature_points"][nose_tip]["name"] = "chin"; }},
      {".index'", [&](json& j) { j["feature_points"][nose_tip]["index"] = 0; }},
      {nt + ".position'", [&](json& j) { j["feature_points"][nose_tip]["position"][2] = 0.5; }},
      {"already holds",
       [&](json& j) {
         j["feature_points"][nose_tip]["vertex"] = j["feature_points"][non_key]["vertex"];
         j["feature_points"][nose_tip].erase("position");
       }},
      {nk + ".drivers.front'",
       [&](json& j) { j["feature_points"][non_key]["drivers"]["front"][0] = "no_such_point"; }},
      {nk + ".drivers.side'",
       [&](json& j) { j["feature_points"][non_key]["drivers"]["side"][1] = "jaw_contour_6_left"; }},
      {nk + ".drivers.front'",
       [&](json& j) {
         j["feature_points"][non_key]["drivers"]["front"] = {"chin", "chin"};
       }},
      {nk + ".drivers'", [&](json& j) { j["feature_points"][non_key]["drivers"] = nullptr; }},
      {nt + ".mirror'", [&](json& j) { j["feature_points"][nose_tip]["mirror"] = "chin"; }},
      {nt + ".estimate_from'",
       [&](json& j) {
         j["feature_points"][nose_tip]["estimate_from"] = {"chin", "jaw_contour_7_left", "nasion"};
       }},
      {"'registration_landmarks[0]'",
       [](json& j) { j["registration_landmarks"][0] = "jaw_contour_7_left"; }},
      {"'registration_landmarks'",
       [](json& j) {
         j["registration_landmarks"] = {"nose_tip", "chin"};
       }},
      {"'vertex_mirror'", [](json& j) { j["vertex_mirror"].erase(j["vertex_mirror"].size() - 1); }},
      {"'vertex_mirror[1]'", [](json& j) { j["vertex_mirror"][1] = 2; }},
      {"'vertex_groups.face[0]'", [](json& j) { j["vertex_groups"]["face"][0] = 99999999; }},
      {"'ibug68.30'", [](json& j) { j["ibug68"]["30"] = "chin"; }},
      {"'lip_frames.upper[0]'",
       [](json& j) {
         j["lip_frames"] = {{"upper", {"nowhere"}}};
       }},
      {"'lip_regions.lower_lip[0]'",
       [](json& j) {
         j["lip_regions"] = {{"lower_lip", {-3}}};
       }},
      {"'lip_contours.window.v_max'",
       [](json& j) {
         j["lip_contours"] = {{"window", {{"u_min", 0}, {"u_max", 1}, {"v_min", 0}}}};
       }},
      {"'lid_margins.right.lower_lid[1]'",
       [](json& j) {
         j["lid_margins"] = {{"right", {{"lower_lid", {4, 99999999}}}}};
       }},
      {"'lid_margins.left'",
       [](json& j) {
         j["lid_margins"] = {{"left", {{"upper_lid", {4, 5}}, {"lower_lid", {6, 5}}}}};
       }},
      {"'lid_margins.left'", [](json& j) { j["lid_margins"] = {{"left", 3}}; }},
      {"'lid_regions.right'",
       [](json& j) {
         j["lid_regions"] = {{"right", {{"upper_lid", {1, 2}}, {"lower_lid", {2}}}}};
       }},
      {"'lid_regions'", [](json& j) { j["lid_regions"] = {1, 2}; }},
      {"'back_of_head_points[0].reference'",
       [](json& j) { j["back_of_head_points"][0]["reference"] = "nowhere"; }},
  };
  for (const Case& c : cases) {
    const std::string message = load_error(c.edit);
    ASSERT_FALSE(message.empty()) << "no error for " << c.field;
    EXPECT_NE(message.find(c.field), std::string::npos)
        << "expected " << c.field << " in: " << message;
  }
}

TEST(HeadTemplate, FileProblems) {
  EXPECT_THROW(load_template(test::temp_path(".json")), InvalidInput);
  const std::string broken = test::write_text(".json", "{\"format\": ");
  try {
    load_template(broken);
    FAIL() << "malformed JSON accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos);
  }
  EXPECT_THROW(load_template(write_edited([](json& j) { j["mesh"] = "/nonexistent/head.obj"; })),
               InvalidInput);
}

// A base mesh of the user's own with its own JSON: nothing depends on the generic head.
TEST(HeadTemplate, LoadsAUsersOwnTemplate) {
  const std::string dir = test::temp_path("_template");
  std::filesystem::create_directories(dir);
  Mesh cube = test::make_cube_quads();
  save_mesh(dir + "/cube.obj", cube);
  auto point = [&](const std::string& name, int index, int vertex, bool key,
                   const std::string& side, const std::string& mirror) {
    json p = {{"name", name}, {"index", index},   {"vertex", vertex}, {"key", key},
              {"side", side}, {"mirror", mirror}, {"ibug68", nullptr}};
    if (!key) p["drivers"] = {{"front", {"a", "b"}}, {"side", {"a", "c"}}};
    return p;
  };
  const json j = {{"format", "head_recon.template"},
                  {"version", 1},
                  {"mesh", "cube.obj"},
                  {"feature_points",
                   {point("d", 3, 7, false, "mid", "d"), point("a", 0, 0, true, "mid", "a"),
                    point("b", 1, 1, true, "mid", "b"), point("c", 2, 2, true, "mid", "c")}},
                  {"registration_landmarks", {"a", "b", "c"}}};
  std::ofstream(dir + "/generic_head.json") << j.dump();
  const HeadTemplate t = load_template(dir);
  ASSERT_EQ(t.points.size(), 4u);
  EXPECT_EQ(t.points[3].name, "d");
  EXPECT_EQ(t.points[3].position, cube.V.row(7).transpose());
  EXPECT_EQ(t.key_indices(), (std::vector<int>{0, 1, 2}));
  EXPECT_TRUE(t.ibug68.empty());
}

}  // namespace
}  // namespace head_recon
