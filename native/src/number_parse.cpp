#include "head_recon/number_parse.h"

#include <algorithm>
#include <charconv>
#include <limits>
#include <system_error>

namespace head_recon {

namespace {

// The token without its one optional '+'; false when nothing, or another sign, follows it.
bool strip_plus(std::string_view& token) {
  if (!token.empty() && token[0] == '+') {
    token.remove_prefix(1);
    if (!token.empty() && token[0] == '-') return false;
  }
  return !token.empty();
}

// Whether a decimal number that std::from_chars reported out of range is above the
// largest double (true) or below the smallest denormal (false): the sign of the decimal
// exponent of its first significant digit ("12e400" -> 401, "0.01e-400" -> -402).
bool overflows(std::string_view number) {
  if (!number.empty() && number[0] == '-') number.remove_prefix(1);
  const size_t e = number.find_first_of("eE");
  const std::string_view mantissa = number.substr(0, e);
  const size_t point = std::min(mantissa.find('.'), mantissa.size());
  const size_t first = mantissa.find_first_of("123456789");
  if (first == std::string_view::npos) return false;
  const long long lead = first < point ? static_cast<long long>(point - first - 1)
                                       : -static_cast<long long>(first - point);
  if (e == std::string_view::npos) return lead > 0;
  std::string_view exponent = number.substr(e + 1);
  const bool negative = !exponent.empty() && exponent[0] == '-';
  if (!exponent.empty() && (exponent[0] == '-' || exponent[0] == '+')) exponent.remove_prefix(1);
  long long x = 0;
  const auto result = std::from_chars(exponent.data(), exponent.data() + exponent.size(), x);
  if (result.ec != std::errc()) return !negative;  // an exponent beyond long long
  return negative ? lead > x : x > -lead;
}

template <typename T>
bool parse_whole_integer(std::string_view token, T& value) {
  if (!strip_plus(token)) return false;
  const char* last = token.data() + token.size();
  const auto result = std::from_chars(token.data(), last, value);
  return result.ec == std::errc() && result.ptr == last;
}

}  // namespace

bool parse_double(std::string_view token, double& value) {
  if (!strip_plus(token)) return false;
  const char* last = token.data() + token.size();
  const auto result = std::from_chars(token.data(), last, value);
  if (result.ptr != last) return false;
  if (result.ec == std::errc::result_out_of_range) {
    const double magnitude = overflows(token) ? std::numeric_limits<double>::infinity() : 0.0;
    value = token[0] == '-' ? -magnitude : magnitude;
    return true;
  }
  return result.ec == std::errc();
}

bool parse_integer(std::string_view token, long long& value) {
  return parse_whole_integer(token, value);
}

bool parse_integer(std::string_view token, int& value) { return parse_whole_integer(token, value); }

}  // namespace head_recon
