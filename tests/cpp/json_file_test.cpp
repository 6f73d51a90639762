#include "head_recon/json_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/io.h"
#include "head_recon/landmarks.h"
#include "helpers/cli.h"
#include "helpers/meshes.h"

namespace head_recon {
namespace {

using nlohmann::json;

const std::string kTemplateDir = HEAD_RECON_SOURCE_DIR "/blend_templates";

// Message of the InvalidInput thrown by `body`; fails the test if none is thrown.
template <class Body>
std::string invalid_input_message(Body body) {
  try {
    body();
  } catch (const InvalidInput& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InvalidInput, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected InvalidInput, nothing was thrown";
  return {};
}

std::string parse_error(const std::string& text) {
  return invalid_input_message([&] { parse_json(text, "f.json"); });
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

}  // namespace

TEST(JsonFile, ParsesWhatItShould) {
  const json j = parse_json(R"({"a": [1, 2.5, {"b": null}], "c": {"a": true}, "d": "\u0041"})",
                            "f.json");
  EXPECT_EQ(j["a"][1].get<double>(), 2.5);
  EXPECT_TRUE(j["a"][2]["b"].is_null());
  EXPECT_TRUE(j["c"]["a"].get<bool>());  // the same key in two objects is fine
  EXPECT_EQ(j["d"], "A");
  // One object per list item may repeat the keys of the others.
  EXPECT_EQ(parse_json(R"([{"x": 1}, {"x": 2}])", "f.json")[1]["x"], 2);
}

TEST(JsonFile, SyntaxErrorsNameTheFileLineAndColumn) {
  EXPECT_EQ(parse_error("{\n  \"a\": 1,\n  x\n}"),
            "f.json: line 3, column 3: malformed JSON: syntax error while parsing object key - "
            "invalid literal; last read: '1,<U+000A>  x'; expected string literal");
  const std::string truncated = parse_error("{\"format\": ");
  EXPECT_CONTAINS(truncated, "f.json: line 1, column 11: malformed JSON: ");
  EXPECT_CONTAINS(truncated, "unexpected end of input");
  EXPECT_CONTAINS(parse_error(""), "f.json: line 1, column 1: malformed JSON: ");
  EXPECT_CONTAINS(parse_error("[1, 2,]"), "f.json: line 1, column 7: malformed JSON: ");
  EXPECT_CONTAINS(parse_error("{\"a\": 1} // note"), "line 1, column 10: malformed JSON");
  // The parser reads one character past a number before it converts it.
  EXPECT_CONTAINS(parse_error("[1e400]"), "line 1, column 7: malformed JSON: number overflow");
}

TEST(JsonFile, DuplicateKeysAreRejectedAtAnyDepth) {
  EXPECT_EQ(parse_error("{\"a\": 1,\n \"a\": 2}"),
            "f.json: line 2: \"a\" appears twice in one object");
  EXPECT_EQ(parse_error("{\"a\": {\"b\": 1,\n\n \"b\": 2}}"),
            "f.json: line 3: \"b\" appears twice in one object");
  EXPECT_EQ(parse_error("[0, [{\"x\": 1, \"y\": 2, \"x\": 3}]]"),
            "f.json: line 1: \"x\" appears twice in one object");
  // An inner object's keys do not hide a repeat in the outer one.
  EXPECT_EQ(parse_error("{\"a\": {\"a\": 1}, \"b\": 2,\n\"a\": 3}"),
            "f.json: line 2: \"a\" appears twice in one object");
  // Keys are compared after unescaping.
  EXPECT_EQ(parse_error("{\"a\": 1, \"\\u0061\": 2}"),
            "f.json: line 1: \"a\" appears twice in one object");
  // A repeated key with bytes no terminal should get is quoted escaped.
  EXPECT_EQ(parse_error("{\"a\x7f\": 1, \"a\x7f\": 2}"),
            "f.json: line 1: \"a\\x7f\" appears twice in one object");
}

TEST(JsonFile, FilesThatCannotBeRead) {
  const std::string missing = test::temp_path("_missing.json");
  EXPECT_EQ(invalid_input_message([&] { read_json_file(missing, "pairs file"); }),
            missing + ": cannot open the pairs file (No such file or directory)");
  const std::string dir = test::temp_path("_dir");
  std::filesystem::create_directory(dir);
  EXPECT_EQ(invalid_input_message([&] { read_json_file(dir, "pairs file"); }),
            dir + ": cannot open the pairs file (it is a directory)");
  const std::string path = test::write_text(".json", "{\"a\": 1, \"a\": 1}");
  EXPECT_EQ(invalid_input_message([&] { read_json_file(path, "pairs file"); }),
            path + ": line 1: \"a\" appears twice in one object");
  EXPECT_EQ(read_json_file(test::write_text(".json", "{\"a\": [1]}"), "pairs file")["a"][0], 1);
}

// Every caller reads its files through read_json_file, so each rejects a repeated key.

TEST(JsonFile, LandmarkFilesRejectDuplicateKeys) {
  const HeadTemplate t = load_template(kTemplateDir);
  const std::string top = test::write_text(
      ".json", "{\"format\": \"head_recon.landmarks\", \"version\": 1, \"version\": 1,\n"
               "\"points\": {\"nose_tip\": [1, 2, 3]}}");
  EXPECT_EQ(invalid_input_message([&] { load_landmarks(top, t); }),
            top + ": line 1: \"version\" appears twice in one object");
  // menpo v2 with the points given twice in the 'landmarks' object.
  std::string rows;
  for (int i = 0; i < 68; ++i) rows += std::string(i ? ", " : "") + "[" + std::to_string(i) + ", 0, 0]";
  const std::string nested = test::write_text(
      ".ljson", "{\"landmarks\": {\"points\": [" + rows + "],\n\"points\": [" + rows + "]}}");
  EXPECT_EQ(invalid_input_message([&] { load_landmarks(nested, t); }),
            nested + ": line 2: \"points\" appears twice in one object");
  const std::string missing = test::temp_path("_missing.json");
  EXPECT_CONTAINS(invalid_input_message([&] { load_landmarks(missing, t); }),
                  missing + ": cannot open the landmark file (");
}

TEST(JsonFile, TemplatesRejectDuplicateKeys) {
  json j = read_json_file(kTemplateDir + "/generic_head.json", "template file");
  j["mesh"] = kTemplateDir + "/generic_head.obj";
  const std::string text = j.dump(1);
  ASSERT_NO_THROW(load_template(test::write_text(".json", text)));
  // A feature point record that gives its side twice.
  const std::string record = "\"feature_points\": [\n  {";
  const size_t at = text.find(record);
  ASSERT_NE(at, std::string::npos);
  std::string twice = text;
  twice.insert(at + record.size(), "\"side\": \"mid\", ");
  const std::string path = test::write_text(".json", twice);
  const std::string message = invalid_input_message([&] { load_template(path); });
  EXPECT_CONTAINS(message, path + ": line ");
  EXPECT_CONTAINS(message, ": \"side\" appears twice in one object");
  const std::string missing = test::temp_path("_missing.json");
  EXPECT_CONTAINS(invalid_input_message([&] { load_template(missing); }),
                  missing + ": cannot open the template file (");
}

TEST(JsonFile, CliPairsFilesRejectDuplicateKeys) {
  const std::string mesh = test::temp_path(".obj");
  save_mesh(mesh, test::make_tetrahedron());
  const std::string out = test::temp_path(".ply");
  const std::string pairs = test::write_text(
      ".json",
      "{\"source\": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],\n"
      " \"target\": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],\n"
      " \"source\": [[0,0,0],[2,0,0],[0,2,0],[0,0,2]]}");
  const auto r = test::run_cli("register --source " + mesh + " --target " + mesh + " --pairs " +
                               pairs + " --out " + out);
  test::expect_bad_input(r, pairs + ": line 3: \"source\" appears twice in one object");
  const std::string missing = test::temp_path("_missing.json");
  test::expect_bad_input(test::run_cli("register --source " + mesh + " --target " + mesh +
                                        " --pairs " + missing + " --out " + out),
                         missing + ": cannot open the pairs file (No such file or directory)");
}

}  // namespace head_recon
