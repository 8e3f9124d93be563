#pragma once
// Private to tsobs_model: reading the JSON text of model and gains files.
//
// nlohmann::json's parser with a callback that
//  - tracks the path of the value being parsed, so that a syntax error or a number that
//    overflows a double is reported at its field ("C[0][1]"), not only at a byte offset;
//  - refuses duplicate keys, which nlohmann::json would silently resolve to the last one;
//  - refuses nesting deeper than kMaxJsonDepth. nlohmann::json's parser itself is iterative, but
//    its copy constructor, dump() and operator== recurse once per level: 100000 nested arrays
//    parse fine and then overflow an 8 MB stack as soon as the value is copied or printed.
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <limits>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tsobs::detail {

/// Deepest nesting accepted in a model or gains file. The schemas need 4 levels
/// (jacobian_vertices[v][r][c], G[i][r][c]), the gains file's free-form "options" a few more;
/// at 128 levels the recursive operations above use well under 1 % of an 8 MB stack.
inline constexpr int kMaxJsonDepth = 128;

class JsonTextError : public std::runtime_error {
 public:
  enum class Kind { Syntax, Overflow, DuplicateKey, TooDeep };
  JsonTextError(Kind k, std::string f, const std::string& what, std::size_t b = 0)
      : std::runtime_error(what), kind(k), field(std::move(f)), byte(b) {}
  Kind kind;
  std::string field;      ///< path of the value being parsed when the error occurred ("" = root)
  std::size_t byte = 0;   ///< nlohmann's byte position (Syntax only)
};

/// "[json.exception.parse_error.101] parse error at line 1, ..." -> "parse error at line 1, ...".
inline std::string strip_json_prefix(const std::string& what) {
  const std::size_t close = what.find("] ");
  if (what.rfind("[json.exception", 0) == 0 && close != std::string::npos) return what.substr(close + 2);
  return what;
}

/// `s` with every control character (U+0000-U+001F, U+007F) written as \u00XX. JSON strings may
/// hold them escaped ("a\u0000b"); raw in a message, a NUL cuts what() short (the rest of the
/// message, with the file name, is lost) and escape sequences reach the user's terminal.
inline std::string printable(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7F) {
      static const char* hex = "0123456789ABCDEF";
      out += "\\u00";
      out += hex[c >> 4];
      out += hex[c & 0xF];
    } else {
      out += ch;
    }
  }
  return out;
}

/// The whole of a model or gains file (`what`: "model file", "gains file"), bytes as they are:
/// the JSON reader decides what they mean. Throws Error (a std::invalid_argument) naming the
/// path for a directory, a file that cannot be opened and a read error.
template <class Error>
std::string read_text_file(const std::string& path, const char* what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Error(path + ": is a directory, not a " + what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  return ss.str();
}

/// True when `s` has a control character (see printable).
inline bool has_control_character(const std::string& s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7F) return true;
  }
  return false;
}

/// A path for a message: at most `max` characters (a path at the depth limit is long).
inline std::string shorten_path(const std::string& path, std::size_t max = 80) {
  return printable(path.size() <= max ? path : path.substr(0, max) + "...");
}

/// A JSON value for a message: scalars as JSON (long strings cut), containers by their type.
/// Never dump() a container: it recurses per level and may be huge.
inline std::string describe_json(const nlohmann::json& j) {
  if (j.is_structured()) return j.type_name();
  std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return s.size() <= 60 ? s : s.substr(0, 60) + "...";
}

class JsonPathTracker {
 public:
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.is_array)
        p += "[" + std::to_string(f.index) + "]";
      else if (!f.key.empty())  // empty between a value and the next key
        p += (p.empty() ? "" : ".") + f.key;
    }
    return p;
  }

  bool on_event(nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        frames_.push_back({event == E::array_start, 0, {}, {}});
        if (static_cast<int>(frames_.size()) > kMaxJsonDepth)
          throw JsonTextError(JsonTextError::Kind::TooDeep, path(),
                              "nested deeper than " + std::to_string(kMaxJsonDepth) +
                                  " levels (no model or gains file needs more than a few)");
        break;
      case E::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second)
          throw JsonTextError(JsonTextError::Kind::DuplicateKey, path(), "duplicate key in a JSON object");
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        advance();
        break;
      case E::value: advance(); break;
    }
    return true;
  }

 private:
  struct Frame {
    bool is_array;
    std::size_t index;
    std::string key;
    std::set<std::string> keys;
  };
  /// A value has ended: the next one in an array, or (object) no key until the next is read.
  void advance() {
    if (frames_.empty()) return;
    if (frames_.back().is_array)
      ++frames_.back().index;
    else
      frames_.back().key.clear();
  }
  std::vector<Frame> frames_;
};

/// Container nesting of an already-parsed value (0 for a scalar), without recursion; stops
/// counting once it exceeds `limit`.
inline int json_container_depth(const nlohmann::json& j, int limit = kMaxJsonDepth) {
  std::vector<std::pair<const nlohmann::json*, int>> stack{{&j, 0}};
  int deepest = 0;
  while (!stack.empty()) {
    const auto [v, d] = stack.back();
    stack.pop_back();
    if (!v->is_structured()) continue;
    if (d + 1 > deepest) deepest = d + 1;
    if (deepest > limit) return deepest;
    for (const auto& c : *v) stack.emplace_back(&c, d + 1);
  }
  return deepest;
}

/// Parses `text`; throws JsonTextError (never a json::exception).
inline nlohmann::json parse_json_text(const std::string& text) {
  JsonPathTracker tracker;
  // json::parse copies the callback: it refers to the tracker, which outlives the parse.
  auto cb = [&tracker](int /*depth*/, nlohmann::json::parse_event_t e, nlohmann::json& parsed) {
    return tracker.on_event(e, parsed);
  };
  try {
    return nlohmann::json::parse(text, cb);
  } catch (const nlohmann::json::parse_error& e) {
    throw JsonTextError(JsonTextError::Kind::Syntax, tracker.path(), strip_json_prefix(e.what()), e.byte);
  } catch (const nlohmann::json::out_of_range& e) {
    // out_of_range.406 "number overflow parsing '1e999'": the literal does not fit a double.
    std::string what = strip_json_prefix(e.what());
    const std::size_t q = what.find('\'');
    const std::size_t q2 = q == std::string::npos ? q : what.find('\'', q + 1);
    const std::string literal = q2 == std::string::npos ? what : what.substr(q + 1, q2 - q - 1);
    throw JsonTextError(JsonTextError::Kind::Overflow, tracker.path(),
                        "number out of range (" + literal + " overflows a double)");
  } catch (const nlohmann::json::exception& e) {
    throw JsonTextError(JsonTextError::Kind::Syntax, tracker.path(), strip_json_prefix(e.what()));
  }
}

/// parse_json_text of a file's text, its errors as Error (a std::invalid_argument): a syntax error
/// names the file first, with `syntax_hint` after "not valid JSON", and the field where it
/// occurred; a number that overflows, a duplicate key or too deep a nesting names the field.
template <class Error>
nlohmann::json parse_file_json(const std::string& text, const std::string& source, const char* syntax_hint = "") {
  try {
    return parse_json_text(text);
  } catch (const JsonTextError& e) {
    const std::string field = shorten_path(e.field);
    if (e.kind == JsonTextError::Kind::Syntax)  // about the text, so the file first; the field says where
      throw Error(source + ": not valid JSON" + syntax_hint + (field.empty() ? "" : " (in the value of " + field + ")") +
                  ": " + printable(e.what()) + (e.byte ? " (byte " + std::to_string(e.byte) + ")" : ""));
    throw Error((field.empty() ? std::string("(root)") : field) + ": " + printable(e.what()) + " (in " + source + ")");
  }
}

// ---- Fields of tsobs' own JSON files (gains files, dual certificates) ---------------------------
// Error is the file's exception type (a std::invalid_argument); messages name the field.

inline std::string join_list(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

inline bool one_of(const std::string& s, const std::vector<std::string>& v) {
  for (const auto& x : v)
    if (x == s) return true;
  return false;
}

template <class Error>
[[noreturn]] void fail_field(const std::string& field, const std::string& what) {
  // Keys and strings come from the file: no control character may reach the message.
  throw Error(printable((field.empty() ? std::string("(root)") : field) + ": " + what));
}

/// A number, or null read back as NaN (JSON has no NaN; tsobs writes NaN as null).
template <class Error>
double get_json_number(const nlohmann::json& j, const std::string& field) {
  if (j.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (j.is_number()) {
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail_field<Error>(field, "number out of range (" + j.dump() + ")");
    return v;
  }
  if (j.is_string())
    fail_field<Error>(field, "expected a number or null (null stands for NaN), got the string \"" +
                                 j.get<std::string>() + "\"");
  fail_field<Error>(field, std::string("expected a number or null, got ") + j.type_name());
}

template <class Error>
double get_finite(const nlohmann::json& j, const std::string& field) {
  if (j.is_null()) fail_field<Error>(field, "null (NaN) is not allowed here");
  return get_json_number<Error>(j, field);
}

/// Every string of these files is printed by the commands that read them: no control characters.
template <class Error>
std::string get_string(const nlohmann::json& j, const std::string& field) {
  if (!j.is_string()) fail_field<Error>(field, std::string("expected a string, got ") + j.type_name());
  std::string s = j.get<std::string>();
  if (has_control_character(s)) fail_field<Error>(field, "'" + s + "' contains a control character");
  return s;
}

/// "fnv1a64:" and 16 lower-case hex digits (model_fingerprint).
inline bool is_fingerprint(const std::string& s) {
  const std::string prefix = "fnv1a64:";
  if (s.size() != prefix.size() + 16 || s.compare(0, prefix.size(), prefix) != 0) return false;
  for (std::size_t i = prefix.size(); i < s.size(); ++i)
    if (!((s[i] >= '0' && s[i] <= '9') || (s[i] >= 'a' && s[i] <= 'f'))) return false;
  return true;
}

/// The "schema_version" of a file of kind `what` (read first: a newer file may well have keys this
/// version does not know), in [1, newest]. Compared without get<long long>(), which would wrap an
/// unsigned beyond LLONG_MAX to a negative (so "too old") version.
template <class Error>
int check_schema_version(const nlohmann::json& j, int newest, const char* what, const char* tool_version) {
  const auto v = j.find("schema_version");
  if (v == j.end())
    fail_field<Error>("schema_version", std::string("missing (not a tsobs ") + what + ", or written before versioning)");
  if (!v->is_number_integer()) fail_field<Error>("schema_version", "expected an integer, got " + describe_json(*v));
  const bool newer = v->is_number_unsigned() ? v->get<unsigned long long>() > static_cast<unsigned long long>(newest)
                                             : v->get<long long>() > newest;
  if (newer)
    fail_field<Error>("schema_version", "the file has schema version " + v->dump() + ", this tsobs (" + tool_version +
                                            ") reads up to version " + std::to_string(newest) + ": upgrade tsobs to read it");
  const long long version = v->get<long long>();  // now in [LLONG_MIN, newest]
  if (version < 1)
    fail_field<Error>("schema_version", std::to_string(version) + " is not a valid schema version (versions start at 1)");
  return static_cast<int>(version);
}

}  // namespace tsobs::detail
