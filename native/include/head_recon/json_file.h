#pragma once
// The one way the project reads a JSON file (templates, landmark files, point pairs).

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace head_recon {

/// Parses `text` as JSON (RFC 8259; no comments, no trailing commas). An object that holds
/// the same key twice, at any depth, is an error: the standard leaves its meaning open and
/// a silent "last one wins" would hide a mistake in a hand-edited file. Keys are compared
/// after unescaping ("a" and "\u0061" are the same key).
/// Throws InvalidInput whose message starts with `name` (a file path), for:
/// - a syntax error: "<name>: line L, column C: malformed JSON: <what was expected>";
/// - a duplicate key: "<name>: line L: \"<key>\" appears twice in one object", L being the
///   line of the second occurrence.
nlohmann::json parse_json(std::string_view text, const std::string& name);

/// Reads the file at `path` and parses it with parse_json. `what` names the file's role
/// in the message when it cannot be read: "<path>: cannot open the <what> (<reason>)".
nlohmann::json read_json_file(const std::string& path, const std::string& what);

}  // namespace head_recon
