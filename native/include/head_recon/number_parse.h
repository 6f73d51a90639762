#pragma once
// Whole-token number parsing shared by every reader of text (meshes, landmarks, the
// command line): no locale, no leading white space, no trailing characters.

#include <string_view>

namespace head_recon {

/// Parses all of `token` as a decimal floating-point number into `value`; false (and
/// `value` unspecified) when the token is empty or is not a number from end to end.
/// Policy:
/// - accepted: decimal fixed or scientific notation ("1", "-0.5", ".5", "1.", "2e-3",
///   "1E5"), one optional leading '+', and "nan", "inf", "infinity" in any case. NaN and
///   infinity are returned as such: callers reject them with a message of their own.
/// - out of range: a number whose magnitude is above the largest double ("1e400") gives
///   +-infinity and one below the smallest denormal ("1e-400") gives +-0, the nearest
///   doubles; both return true. (Denormals such as "1e-310" are exact as usual.)
/// - rejected: hexadecimal ("0x1p3"), a sign after the '+' ("+-1"), white space
///   anywhere, and any trailing character ("1.5.2", "3a", "1,5").
bool parse_double(std::string_view token, double& value);

/// Parses all of `token` as a decimal integer into `value` (long long); false when it is
/// empty, not an integer from end to end, or outside the range of long long. One
/// optional leading '+' is accepted ("+7"); "+-7", "7.0", "1e3", "0x10" and " 7" are not.
bool parse_integer(std::string_view token, long long& value);

/// parse_integer for int: false also when the value is outside the range of int.
bool parse_integer(std::string_view token, int& value);

}  // namespace head_recon
