#include "io_text.h"

#include <cmath>

#include "head_recon/exceptions.h"
#include "head_recon/number_parse.h"

namespace head_recon::io_detail {

void fail(const std::string& file, const std::string& problem) {
  // The problem may quote the file's bytes (names, tokens): never raw.
  throw InvalidInput(file + ": " + printable(problem, 2000));
}

void fail_line(const std::string& file, long line, const std::string& problem) {
  fail(file, "line " + std::to_string(line) + ": " + problem);
}

std::string printable(std::string_view bytes, size_t max_bytes) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < bytes.size() && i < max_bytes; ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  if (bytes.size() > max_bytes) out += "...";
  return out;
}

std::string quoted(std::string_view token) { return "'" + printable(token, 40) + "'"; }

std::string describe_non_finite(double x) {
  if (std::isnan(x)) return "nan";
  return x > 0 ? "inf" : "-inf";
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

}  // namespace head_recon::io_detail
