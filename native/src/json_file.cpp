#include "head_recon/json_file.h"

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <vector>

#include "head_recon/exceptions.h"
#include "io_text.h"

namespace head_recon {

namespace {

using nlohmann::json;

// A pointer into the text that remembers the last character the parser read, so that a
// problem the parser reports without a position (a duplicate key) still gets its line.
class TrackingIterator {
 public:
  using iterator_category = std::forward_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  TrackingIterator(const char* p, const char** last_read) : p_(p), last_read_(last_read) {}
  reference operator*() const {
    *last_read_ = p_;
    return *p_;
  }
  TrackingIterator& operator++() {
    ++p_;
    return *this;
  }
  TrackingIterator operator++(int) {
    TrackingIterator before = *this;
    ++p_;
    return before;
  }
  bool operator==(const TrackingIterator& other) const { return p_ == other.p_; }
  bool operator!=(const TrackingIterator& other) const { return p_ != other.p_; }

 private:
  const char* p_;
  const char** last_read_;
};

// "line L, column C" (both from 1) of the character at `at`.
std::string position_of(std::string_view text, const char* at, bool with_column) {
  const size_t offset = std::min(static_cast<size_t>(at - text.data()), text.size());
  const std::string_view before = text.substr(0, offset);
  const long line = 1 + static_cast<long>(std::count(before.begin(), before.end(), '\n'));
  std::string where = "line " + std::to_string(line);
  if (with_column) {
    const size_t newline = before.rfind('\n');
    const size_t column = newline == std::string_view::npos ? offset + 1 : offset - newline;
    where += ", column " + std::to_string(column);
  }
  return where;
}

// nlohmann's message without its "[json.exception...] parse error at ...: " prefix.
std::string description(const json::exception& e) {
  std::string what = e.what();
  if (const size_t tag_end = what.find("] "); what.rfind("[json.exception.", 0) == 0 &&
                                              tag_end != std::string::npos) {
    what.erase(0, tag_end + 2);
  }
  if (what.rfind("parse error", 0) == 0) {
    if (const size_t colon = what.find(": "); colon != std::string::npos) what.erase(0, colon + 2);
  }
  return what;
}

}  // namespace

json parse_json(std::string_view text, const std::string& name) {
  const char* last_read = text.data();
  std::vector<std::set<std::string>> keys;  // the keys of every object being read
  auto reject_duplicates = [&](int /*depth*/, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      keys.emplace_back();
    } else if (event == json::parse_event_t::object_end) {
      if (!keys.empty()) keys.pop_back();
    } else if (event == json::parse_event_t::key && !keys.empty()) {
      const std::string& key = parsed.get_ref<const std::string&>();
      if (!keys.back().insert(key).second) {
        throw InvalidInput(name + ": " + position_of(text, last_read, false) + ": \"" +
                           io_detail::printable(key, 200) + "\" appears twice in one object");
      }
    }
    return true;
  };
  try {
    return json::parse(TrackingIterator(text.data(), &last_read),
                       TrackingIterator(text.data() + text.size(), &last_read), reject_duplicates);
  } catch (const json::exception& e) {
    // nlohmann quotes what it last read: raw bytes of the file, made printable here.
    throw InvalidInput(name + ": " + position_of(text, last_read, true) +
                       ": malformed JSON: " + io_detail::printable(description(e), 200));
  }
}

json read_json_file(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InvalidInput(path + ": cannot open the " + what + " (it is a directory)");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InvalidInput(path + ": cannot open the " + what + " (" +
                       (errno ? std::strerror(errno) : "unknown reason") + ")");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InvalidInput(path + ": cannot read the " + what);
  return parse_json(text.str(), path);
}

}  // namespace head_recon
