#include "head_recon/number_parse.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/io.h"
#include "head_recon/landmarks.h"
#include "helpers/cli.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// The value parse_double gives, or a failure naming the token.
::testing::AssertionResult parses_to(const std::string& token, double expected) {
  double value = -12345;
  if (!parse_double(token, value))
    return ::testing::AssertionFailure() << "'" << token << "' was rejected";
  const bool same = std::isnan(expected) ? std::isnan(value)
                                         : value == expected && std::signbit(value) ==
                                                                    std::signbit(expected);
  if (!same) return ::testing::AssertionFailure() << "'" << token << "' gave " << value;
  return ::testing::AssertionSuccess();
}

bool rejected(const std::string& token) {
  double value = 0;
  return !parse_double(token, value);
}

}  // namespace

TEST(NumberParse, DecimalForms) {
  EXPECT_TRUE(parses_to("1", 1.0));
  EXPECT_TRUE(parses_to("-0.5", -0.5));
  EXPECT_TRUE(parses_to(".5", 0.5));
  EXPECT_TRUE(parses_to("1.", 1.0));
  EXPECT_TRUE(parses_to("2e-3", 2e-3));
  EXPECT_TRUE(parses_to("1E5", 1e5));
  EXPECT_TRUE(parses_to("-0", -0.0));
  EXPECT_TRUE(parses_to("0.1", 0.1));  // correctly rounded, not 0.1000000000000000055...
  EXPECT_TRUE(parses_to("3.141592653589793", M_PI));
}

TEST(NumberParse, OneLeadingPlusButNoSignAfterIt) {
  EXPECT_TRUE(parses_to("+7.5", 7.5));
  EXPECT_TRUE(parses_to("+1e2", 100.0));
  EXPECT_TRUE(rejected("+-1"));
  EXPECT_TRUE(rejected("++1"));
  EXPECT_TRUE(rejected("+"));
  EXPECT_TRUE(rejected("-+1"));
}

TEST(NumberParse, NanAndInfinityAreNumbersForTheCallerToReject) {
  EXPECT_TRUE(parses_to("nan", std::nan("")));
  EXPECT_TRUE(parses_to("NaN", std::nan("")));
  EXPECT_TRUE(parses_to("inf", std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(parses_to("-Infinity", -std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(parses_to("+inf", std::numeric_limits<double>::infinity()));
}

TEST(NumberParse, OutOfRangeGivesTheNearestDouble) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(parses_to("1e400", inf));
  EXPECT_TRUE(parses_to("-1e400", -inf));
  EXPECT_TRUE(parses_to("+1e400", inf));
  EXPECT_TRUE(parses_to("0.00001e313", 1e308));  // in range: the digits count, not only the exponent
  EXPECT_TRUE(parses_to("0.00001e314", inf));
  EXPECT_TRUE(parses_to("1" + std::string(400, '0'), inf));
  EXPECT_TRUE(parses_to("1e99999999999999999999", inf));  // exponent beyond long long
  EXPECT_TRUE(parses_to("1e-400", 0.0));
  EXPECT_TRUE(parses_to("-1e-400", -0.0));
  EXPECT_TRUE(parses_to("12345e-330", 0.0));  // 1.2e-326: below the smallest denormal
  EXPECT_TRUE(parses_to("0." + std::string(400, '0') + "1", 0.0));
  EXPECT_TRUE(parses_to("1e-99999999999999999999", 0.0));
  // Denormals are in range and exact as usual.
  EXPECT_TRUE(parses_to("1e-310", 1e-310));
  EXPECT_TRUE(parses_to("4.9406564584124654e-324", std::numeric_limits<double>::denorm_min()));
  // Largest double and one just past it.
  EXPECT_TRUE(parses_to("1.7976931348623157e308", std::numeric_limits<double>::max()));
  EXPECT_TRUE(parses_to("1.8e308", inf));
}

TEST(NumberParse, HexWhiteSpaceAndTrailingCharactersAreRejected) {
  for (const char* token :
       {"", "0x1p3", "0x10", "1.5.2", "3a", "1,5", " 1", "1 ", "1e", "e5", ".", "-", "x3",
        "1..", "--1", "nan1", "1e5x", "\t2"}) {
    EXPECT_TRUE(rejected(token)) << "'" << token << "'";
  }
}

TEST(NumberParse, Integers) {
  long long big = 0;
  EXPECT_TRUE(parse_integer("42", big));
  EXPECT_EQ(big, 42);
  EXPECT_TRUE(parse_integer("+42", big));
  EXPECT_EQ(big, 42);
  EXPECT_TRUE(parse_integer("-9223372036854775808", big));
  EXPECT_EQ(big, std::numeric_limits<long long>::min());
  EXPECT_TRUE(parse_integer("9223372036854775807", big));
  EXPECT_EQ(big, std::numeric_limits<long long>::max());
  for (const char* token :
       {"", "+", "+-7", "7.0", "1e3", "0x10", " 7", "7 ", "3a", "9223372036854775808",
        "-9223372036854775809", "nan"}) {
    EXPECT_FALSE(parse_integer(token, big)) << "'" << token << "'";
  }
  int small = 0;
  EXPECT_TRUE(parse_integer("2147483647", small));
  EXPECT_EQ(small, std::numeric_limits<int>::max());
  EXPECT_TRUE(parse_integer("+67", small));
  EXPECT_EQ(small, 67);
  EXPECT_FALSE(parse_integer("2147483648", small));
  EXPECT_FALSE(parse_integer("-2147483649", small));
}

// The callers: landmark CSV files and the command line's numeric options parse with the
// same rules.

TEST(NumberParse, LandmarkCsvFollowsThePolicy) {
  const HeadTemplate t = load_template(HEAD_RECON_SOURCE_DIR "/blend_templates");
  const std::string name = t.points[0].name, other = t.points[1].name;
  // 1e-400 is 0 and a leading '+' is fine.
  const Landmarks tiny = load_landmarks(
      test::write_text(".csv", name + ", 1e-400, +2, 3\n" + other + ", 4, 5, 6\n"), t);
  EXPECT_EQ(tiny.points.at(name), Eigen::Vector3d(0, 2, 3));
  // 1e400 is infinite and rejected as such, on any line.
  for (const std::string& text : {name + ", 1e400, 2, 3\n" + other + ", 4, 5, 6\n",
                                  name + ", 1, 2, 3\n" + other + ", 4, -1e400, 6\n"}) {
    try {
      load_landmarks(test::write_text(".csv", text), t);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("not finite (NaN or Inf)"), std::string::npos)
          << e.what();
    }
  }
  // Hexadecimal is not a number: after a first row it is an error, not a header line.
  try {
    load_landmarks(test::write_text(".csv", name + ", 1, 2, 3\n" + other + ", 0x10, 5, 6\n"), t);
    ADD_FAILURE() << "hexadecimal accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("line 2: coordinates are not numbers"), std::string::npos)
        << e.what();
  }
}

TEST(NumberParse, CliOptionsMustBeWholeNumbers) {
  const std::string in = test::temp_path(".off"), out = test::temp_path(".obj");
  save_mesh(in, test::make_icosphere(1));
  // "2x" used to pass as 2 and " 2" as 2; both are rejected now.
  test::expect_bad_input(test::run_cli("subdivide " + in + " " + out + " --levels 2x"),
                         "--levels must be a whole number, got '2x'");
  test::expect_bad_input(test::run_cli("subdivide " + in + " " + out + " --levels ' 2'"),
                         "--levels must be a whole number, got ' 2'");
  const test::CliResult plus = test::run_cli("subdivide " + in + " " + out + " --levels +1");
  EXPECT_EQ(plus.code, 0) << plus.err;
  test::expect_bad_input(test::run_cli("distance " + in + " " + in + " --samples 10k"),
                         "--samples must be a whole number, got '10k'");
  test::expect_bad_input(test::run_cli("distance " + in + " " + in + " --seed -1"),
                         "--seed must be a whole number from 0 to 4294967295, got '-1'");
  test::expect_bad_input(test::run_cli("distance " + in + " " + in + " --seed 4294967296"),
                         "--seed must be a whole number from 0 to 4294967295");
}

TEST(NumberParse, CliSeedChoosesTheSurfaceSamples) {
  const std::string a = test::temp_path(".ply"), b = test::temp_path(".ply");
  save_mesh(a, test::make_icosphere(2));
  save_mesh(b, test::make_ellipsoid(24, 16, 1.0, 1.1, 0.9));
  auto mean = [&](const std::string& seed) {
    const test::CliResult r =
        test::run_cli("distance " + a + " " + b + " --samples 300 --json" + seed);
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(r.out)["a_to_b"]["mean"].get<double>();
  };
  EXPECT_EQ(mean(""), mean(" --seed 1"));  // 1 is the default
  EXPECT_NE(mean(" --seed 1"), mean(" --seed 2"));
}
