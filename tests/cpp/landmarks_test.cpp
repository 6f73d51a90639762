#include "head_recon/landmarks.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "helpers/meshes.h"

namespace head_recon {
namespace {

using nlohmann::json;

const HeadTemplate& generic() {
  static const HeadTemplate t = load_template(HEAD_RECON_SOURCE_DIR "/blend_templates");
  return t;
}

// A scan pose: millimetres, turned and moved, so nothing works by accident in template space.
Eigen::Vector3d scan_pose(const Eigen::Vector3d& p) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()) *
                             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  return 1000.0 * R * p + Eigen::Vector3d(12.5, -40.0, 310.0);
}

Eigen::Vector3d posed(const std::string& name) {
  const HeadTemplate& t = generic();
  return scan_pose(t.points[t.index_of(name)].position);
}

// The iBUG points of the template in the scan pose, in iBUG order: 68, or 51 (17-67).
std::vector<Eigen::Vector3d> ibug_rows(int count) {
  std::vector<Eigen::Vector3d> rows;
  for (int i = 68 - count; i < 68; ++i) rows.push_back(posed(generic().ibug68.at(i)));
  return rows;
}

json json_rows(const std::vector<Eigen::Vector3d>& rows) {
  json list = json::array();
  for (const Eigen::Vector3d& p : rows) list.push_back({p.x(), p.y(), p.z()});
  return list;
}

std::string csv_text(const std::vector<Eigen::Vector3d>& rows, const std::string& sep) {
  std::ostringstream text;
  text.precision(17);
  for (const Eigen::Vector3d& p : rows) text << p.x() << sep << p.y() << sep << p.z() << "\n";
  return text.str();
}

// A .npy file as numpy writes it: magic, version 1.0, header padded to 64 bytes, data.
std::string write_npy(const std::vector<Eigen::Vector3d>& rows, const std::string& descr,
                      bool fortran) {
  std::string header = "{'descr': '" + descr +
                       "', 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': (" +
                       std::to_string(rows.size()) + ", 3), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string bytes = "\x93NUMPY";
  bytes += '\x01';
  bytes += '\x00';
  bytes += static_cast<char>(header.size() & 0xff);
  bytes += static_cast<char>(header.size() >> 8);
  bytes += header;
  const std::size_t n = rows.size();
  for (std::size_t e = 0; e < 3 * n; ++e) {
    const std::size_t i = fortran ? e % n : e / 3, k = fortran ? e / n : e % 3;
    const double d = rows[i][static_cast<Eigen::Index>(k)];
    if (descr == "<f8") {
      char b[8];
      std::memcpy(b, &d, 8);
      bytes.append(b, 8);
    } else {
      const float f = static_cast<float>(d);
      char b[4];
      std::memcpy(b, &f, 4);
      bytes.append(b, 4);
    }
  }
  return test::write_text(".npy", bytes);
}

void expect_ibug(const Landmarks& l, int count, double tolerance) {
  ASSERT_EQ(l.points.size(), static_cast<std::size_t>(count));
  for (int i = 68 - count; i < 68; ++i) {
    const std::string& name = generic().ibug68.at(i);
    ASSERT_TRUE(l.points.count(name)) << name;
    EXPECT_LE((l.points.at(name) - posed(name)).norm(), tolerance) << name;
  }
}

// The message of the InvalidInput that `call` throws ("" if none).
std::string error_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

void expect_load_error(const std::string& path, const std::string& expected) {
  const std::string message = error_of([&] { load_landmarks(path, generic()); });
  ASSERT_FALSE(message.empty()) << "no error for " << path << " (expected " << expected << ")";
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find(expected), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(Landmarks, ProjectJsonRoundTripIsExact) {
  Landmarks l;
  l.units = "mm";
  for (const FeaturePoint& p : generic().points) {
    if (p.key) l.points[p.name] = scan_pose(p.position);
  }
  const std::string path = test::temp_path(".json");
  save_landmarks(path, l);
  const Landmarks back = load_landmarks(path, generic());
  EXPECT_EQ(back.units, "mm");
  EXPECT_EQ(back.points, l.points);
  std::ifstream in(path);
  const json j = json::parse(in);
  EXPECT_EQ(j["format"], "head_recon.landmarks");
  EXPECT_EQ(j["version"], 1);
}

TEST(Landmarks, IbugJsonLists) {
  expect_ibug(load_landmarks(test::write_text(".json", json_rows(ibug_rows(68)).dump()), generic()),
              68, 0);
  expect_ibug(load_landmarks(test::write_text(".json", json_rows(ibug_rows(51)).dump()), generic()),
              51, 0);
}

TEST(Landmarks, MenpoLjsonVersions) {
  const std::vector<Eigen::Vector3d> rows = ibug_rows(68);
  const json v2 = {
      {"version", 2}, {"labels", json::array()}, {"landmarks", {{"points", json_rows(rows)}}}};
  expect_ibug(load_landmarks(test::write_text(".ljson", v2.dump()), generic()), 68, 0);

  json v1 = {{"version", 1}, {"groups", json::array()}};
  json group = {{"label", "all"}, {"landmarks", json::array()}};
  for (const Eigen::Vector3d& p : ibug_rows(51))
    group["landmarks"].push_back({{"point", {p.x(), p.y(), p.z()}}});
  v1["groups"].push_back(group);
  expect_ibug(load_landmarks(test::write_text(".ljson", v1.dump()), generic()), 51, 0);

  const json v3 = {
      {"version", 3},
      {"groups",
       {{"face_ibug_68", {{"landmarks", {{"points", json_rows(rows)}}}, {"labels", json::array()}}},
        {"other", {{"landmarks", {{"points", json_rows({rows[0], rows[1]})}}}}}}}};
  expect_ibug(load_landmarks(test::write_text(".ljson", v3.dump()), generic()), 68, 0);

  // Parts listed out of iBUG order (as menpo3d's james.ljson lists them), with the labels'
  // masks saying where each part is: read back in iBUG order.
  const std::vector<std::pair<std::string, std::pair<int, int>>> file_parts = {
      {"chin", {0, 17}}, {"leye", {36, 6}}, {"reye", {42, 6}}, {"leyebrow", {17, 5}},
      {"nose", {27, 9}}, {"reyebrow", {22, 5}}, {"mouth", {48, 20}}};
  auto shuffled = [&](int first_skipped_part) {
    json points = json::array(), labels = json::array();
    int next = 0;
    for (std::size_t k = static_cast<std::size_t>(first_skipped_part); k < file_parts.size(); ++k) {
      const auto& [label, span] = file_parts[k];
      json mask = json::array();
      for (int i = span.first; i < span.first + span.second; ++i) {
        const Eigen::Vector3d p = rows[static_cast<std::size_t>(i)];
        points.push_back({p.x(), p.y(), p.z()});
        mask.push_back(next++);
      }
      labels.push_back({{"label", label}, {"mask", mask}});
    }
    return json{{"version", 3},
                {"groups", {{"LJSON", {{"labels", labels}, {"landmarks", {{"points", points}}}}}}}};
  };
  expect_ibug(load_landmarks(test::write_text(".ljson", shuffled(0).dump()), generic()), 68, 0);
  json v2_shuffled = {{"version", 2},
                      {"labels", shuffled(0)["groups"]["LJSON"]["labels"]},
                      {"landmarks", shuffled(0)["groups"]["LJSON"]["landmarks"]}};
  expect_ibug(load_landmarks(test::write_text(".ljson", v2_shuffled.dump()), generic()), 68, 0);
  json only_nose = shuffled(0);
  only_nose["groups"]["LJSON"]["labels"] = json::array({only_nose["groups"]["LJSON"]["labels"][4]});
  expect_load_error(test::write_text(".ljson", only_nose.dump()), "1 of the iBUG parts");
  json short_mouth = shuffled(0);
  short_mouth["groups"]["LJSON"]["labels"][6]["mask"].erase(0);
  expect_load_error(test::write_text(".ljson", short_mouth.dump()), "'mouth' has 19 points");

  json flat = v2;
  for (json& p : flat["landmarks"]["points"]) p.erase(2);
  expect_load_error(test::write_text(".ljson", flat.dump()), "2D");
  json missing = v2;
  missing["landmarks"]["points"][5] = {nullptr, nullptr, nullptr};
  expect_load_error(test::write_text(".ljson", missing.dump()), "null");
}

TEST(Landmarks, NumpyFiles) {
  for (const bool fortran : {false, true}) {
    expect_ibug(load_landmarks(write_npy(ibug_rows(68), "<f8", fortran), generic()), 68, 0);
    expect_ibug(load_landmarks(write_npy(ibug_rows(51), "<f8", fortran), generic()), 51, 0);
  }
  // float32 keeps about 7 digits of coordinates of a few hundred millimetres.
  expect_ibug(load_landmarks(write_npy(ibug_rows(68), "<f4", false), generic()), 68, 1e-4);
  expect_load_error(write_npy(ibug_rows(68), ">f8", false), "dtype");
  expect_load_error(write_npy(ibug_rows(67), "<f8", false), "got 67");
  std::vector<Eigen::Vector3d> nan_rows = ibug_rows(51);
  nan_rows[3].y() = std::numeric_limits<double>::quiet_NaN();
  expect_load_error(write_npy(nan_rows, "<f8", false), "not finite");
  expect_load_error(test::write_text(".npy", "\x93NUMPY\x01"), "not a NumPy");
}

TEST(Landmarks, CsvAndText) {
  expect_ibug(
      load_landmarks(test::write_text(".csv", "x,y,z\n" + csv_text(ibug_rows(68), ",")), generic()),
      68, 0);
  expect_ibug(load_landmarks(test::write_text(".txt", "# iBUG-51\n" + csv_text(ibug_rows(51), " ")),
                             generic()),
              51, 0);
  std::ostringstream labelled;
  labelled.precision(17);
  labelled << "name,x,y,z\n";
  for (const FeaturePoint& p : generic().points) {
    if (!p.key) continue;
    const Eigen::Vector3d q = posed(p.name);
    labelled << p.name << "," << q.x() << "," << q.y() << "," << q.z() << "\n";
  }
  const Landmarks named = load_landmarks(test::write_text(".csv", labelled.str()), generic());
  EXPECT_EQ(named.points.size(), generic().key_indices().size());
  EXPECT_EQ(named.points.at("nose_tip"), posed("nose_tip"));

  const Eigen::Vector3d q = posed(generic().ibug68.at(30));
  std::ostringstream by_index;
  by_index.precision(17);
  by_index << "30; " << q.x() << "; " << q.y() << "; " << q.z() << "\n";
  const Landmarks indexed = load_landmarks(test::write_text(".csv", by_index.str()), generic());
  EXPECT_EQ(indexed.points.at(generic().ibug68.at(30)), q);
}

TEST(Landmarks, Errors) {
  expect_load_error(test::temp_path(".json"), "cannot open");
  expect_load_error(test::write_text(".pts", "1 2 3\n"), "extension");
  expect_load_error(test::write_text(".json", "[]"), "no landmarks");
  expect_load_error(test::write_text(".csv", "x,y,z\n"), "no landmarks");
  expect_load_error(
      test::write_text(".json",
                       R"({"format": "head_recon.landmarks", "version": 1, "points": {}})"),
      "no landmarks");
  std::vector<Eigen::Vector3d> rows = ibug_rows(68);
  rows.pop_back();
  expect_load_error(test::write_text(".json", json_rows(rows).dump()), "got 67");
  expect_load_error(test::write_text(".csv", csv_text(rows, ",")), "got 67");
  expect_load_error(test::write_text(".csv", "1,2,3\n4,nan,6\n"), "not finite");
  expect_load_error(test::write_text(".json", "{\"format\": "), "malformed JSON");
  expect_load_error(
      test::write_text(".json",
                       R"({"format": "head_recon.landmarks", "version": 2, "points": {}})"),
      "version");

  const std::string unknown = test::write_text(
      ".json",
      R"({"format": "head_recon.landmarks", "version": 1, "points": {"nose_top": [1, 2, 3]}})");
  expect_load_error(unknown, "unknown landmark \"nose_top\"");
  expect_load_error(unknown, generic().points[0].name);  // the valid names are listed

  expect_load_error(test::write_text(".json", R"({"format": "head_recon.landmarks", "version": 1,
      "points": {"nose_tip": [1, 2, 3], "chin": [1, 2, 3]}})"),
                    "same position");
  expect_load_error(test::write_text(".json", R"({"format": "head_recon.landmarks", "version": 1,
      "points": {"nose_tip": [1, 2, 3], "nose_tip": [4, 5, 6]}})"),
                    "twice");
  expect_load_error(test::write_text(".csv", "30,1,2,3\n30,4,5,6\n"), "iBUG-68 point 30");
  std::vector<Eigen::Vector3d> twice = ibug_rows(68);
  twice[40] = twice[41];
  expect_load_error(test::write_text(".json", json_rows(twice).dump()), "same position");
}

TEST(Landmarks, FiftyOneInnerPointsGiveEveryKeyPointByEstimation) {
  const HeadTemplate& t = generic();
  const Landmarks given = load_landmarks(write_npy(ibug_rows(51), "<f8", false), t);
  const Landmarks complete = complete_key_points(given, t);
  std::vector<std::string> expected_estimated;
  for (const int k : t.key_indices()) {
    const FeaturePoint& p = t.points[k];
    ASSERT_TRUE(complete.points.count(p.name)) << p.name;
    if (!p.ibug51) expected_estimated.push_back(p.name);
    // The input is an exact similarity of the template, so the estimate is exact too.
    EXPECT_LE((complete.points.at(p.name) - posed(p.name)).norm(), 1e-9) << p.name;
  }
  EXPECT_EQ(complete.estimated, expected_estimated);
  EXPECT_FALSE(expected_estimated.empty());
  for (const auto& [name, p] : given.points)
    EXPECT_EQ(complete.points.at(name), p);  // kept as given
}

TEST(Landmarks, EstimationFollowsTheGivenPointsNotTheTemplate) {
  // Perturb one estimate_from point: the estimate must move (it is not the template's).
  const HeadTemplate& t = generic();
  const Landmarks given = load_landmarks(write_npy(ibug_rows(68), "<f8", false), t);
  const FeaturePoint& forehead = t.points[t.index_of("forehead_center")];
  ASSERT_FALSE(forehead.estimate_from.empty());
  Landmarks moved = given;
  for (const std::string& name : forehead.estimate_from)
    moved.points[name] += Eigen::Vector3d(0, 25, 0);
  const Landmarks a = complete_key_points(given, t), b = complete_key_points(moved, t);
  EXPECT_NEAR((b.points.at(forehead.name) - a.points.at(forehead.name)).y(), 25.0, 1e-9);
}

TEST(Landmarks, MissingKeyPointsThatCannotBeEstimatedAreNamed) {
  const HeadTemplate& t = generic();
  Landmarks l;
  l.points["nose_tip"] = posed("nose_tip");
  l.points["chin"] = posed("chin");
  const std::string message = error_of([&] { complete_key_points(l, t); });
  EXPECT_NE(message.find("nasion"), std::string::npos) << message;
  EXPECT_NE(message.find("forehead_center (estimated from points not given"), std::string::npos)
      << message;
  EXPECT_EQ(message.find("nose_tip"), std::string::npos) << message;  // given: not missing

  // Estimate-from points all on one line cannot give a rotation.
  Landmarks line = load_landmarks(write_npy(ibug_rows(68), "<f8", false), t);
  const FeaturePoint& ear = t.points[t.index_of("ear_top_left")];
  for (std::size_t k = 0; k < ear.estimate_from.size(); ++k) {
    line.points[ear.estimate_from[k]] = Eigen::Vector3d(double(k), 2.0 * double(k), 0);
  }
  EXPECT_NE(error_of([&] { complete_key_points(line, t); }).find("collinear"), std::string::npos);

  Landmarks stranger;
  stranger.points["not_a_point"] = Eigen::Vector3d::Zero();
  EXPECT_THROW(complete_key_points(stranger, t), InvalidInput);
}

TEST(Landmarks, SaveRejectsNonFinitePoints) {
  Landmarks l;
  l.points["nose_tip"] = Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0);
  EXPECT_THROW(save_landmarks(test::temp_path(".json"), l), InvalidInput);
  l.points["nose_tip"] = Eigen::Vector3d::Zero();
  EXPECT_THROW(save_landmarks("/nonexistent/dir/l.json", l), InvalidInput);
}

}  // namespace
}  // namespace head_recon
