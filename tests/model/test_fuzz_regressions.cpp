// Regressions of the model- and gains-file readers, each named after the bug it pins (found by
// the bad-input corpus, tests/badinput/, and the libFuzzer targets, tests/fuzz/).
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <csignal>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace tsobs;
using nlohmann::json;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

const char* kTwoRule = R"({ "name": "example", "states": ["x1", "x2"], "inputs": ["u"], "outputs": ["y"],
  "rules": [ { "A": [[-1, 2], [1, -3]], "B": [[0], [1]] },
             { "A": [[-0.8, 1.5], [1.3, -2.7]], "B": [[0], [1]] } ],
  "C": [[1, 0]],
  "premises": [ { "name": "z", "min": -2, "max": 2, "coeffs": { "x1": 1 } } ],
  "domain": { "x1": [-2, 2], "x2": [-4, 4] } })";

/// A valid gains file for kTwoRule's shape (n = 2, p = 1, 2 rules).
json good_gains() {
  return json::parse(R"({"schema_version": 1, "model_fingerprint": "fnv1a64:0123456789abcdef",
    "condition": "nominal", "objective": "feasible", "options": {"backend": "ipopt"},
    "P": [[1.5, 0.25], [0.25, 1.125]], "G": [[[1.0], [0.5]], [[0.875], [0.625]]], "alpha": 0.0,
    "iterations": 12})");
}

std::string nested_arrays(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

/// `text` with the first occurrence of `what` replaced by `with`.
std::string replace(std::string text, const std::string& what, const std::string& with) {
  const std::size_t at = text.find(what);
  REQUIRE(at != std::string::npos);
  return text.replace(at, what.size(), with);
}

struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "tsobs-fuzzreg-XXXXXX").string();
    REQUIRE(::mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = (path / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

}  // namespace

// Bug: gains_from_json copied "options" (nlohmann's copy constructor recurses once per level)
// and dump()ed a non-integer schema_version: 100000 nested arrays there overflowed the stack
// (SIGSEGV in `tsobs verify`). Now refused, naming the field, without recursion.
TEST_CASE("deep_nesting_gains_stack_overflow", "[regression][badinput][gains]") {
  constexpr int kDepth = 100000;
  const std::string deep = nested_arrays(kDepth);
  std::string text = good_gains().dump();
  const std::string with_options = replace(text, R"({"backend":"ipopt"})", R"({"a":)" + deep + "}");
  const std::string with_version = replace(text, R"("schema_version":1)", R"("schema_version":)" + deep);

  // Parsed first (nlohmann's parser is iterative), then read: the public API on parsed JSON.
  CHECK_THROWS_WITH(gains_from_json(json::parse(with_options)), StartsWith("options: nested deeper than"));
  CHECK_THROWS_WITH(gains_from_json(json::parse(with_version)), StartsWith("schema_version: expected an integer, got array"));
  // From a file: refused while parsing, at the field.
  TempDir dir;
  CHECK_THROWS_WITH(load_gains_file(dir.write("o.json", with_options)), StartsWith("options.a[0][0]") && Contains("nested deeper than"));
  CHECK_THROWS_WITH(load_gains_file(dir.write("v.json", with_version)), StartsWith("schema_version[0]"));
  CHECK_THROWS_WITH(load_gains_file(dir.write("r.json", deep)), Contains("nested deeper than"));
}

TEST_CASE("deep_nesting_model_refused_at_the_field", "[regression][badinput][modelfile]") {
  constexpr int kDepth = 100000;
  CHECK_THROWS_WITH(parse_model(nested_arrays(kDepth), "deep.json"), Contains("nested deeper than") && Contains("deep.json"));
  std::string objects;
  for (int i = 0; i < kDepth; ++i) objects += R"({"a":)";
  objects += "1" + std::string(kDepth, '}');
  CHECK_THROWS_WITH(parse_model(objects, "deep.json"), StartsWith("a.a.a.a") && Contains("nested deeper than"));
  const std::string desc = replace(kTwoRule, R"("name": "example",)", R"("name": "example", "description": )" + nested_arrays(kDepth) + ",");
  CHECK_THROWS_WITH(parse_model(desc, "deep.json"), StartsWith("description[0][0]"));
}

// The depth limit must not refuse real files: the schemas nest 4 levels (G[i][r][c]) and
// "options" is free-form. kMaxJsonDepth = 128 levels in all (model/src/json_text.hpp).
TEST_CASE("depth_limit_accepts_what_files_need", "[regression][gains]") {
  constexpr int kLimit = 128;
  auto with_options_depth = [](int levels) {  // root + "options" object + (levels - 2) arrays
    std::string t = good_gains().dump();
    return replace(t, R"({"backend":"ipopt"})", R"({"a":)" + nested_arrays(levels - 2) + "}");
  };
  TempDir dir;
  const std::string ok = dir.write("ok.json", with_options_depth(kLimit));
  const GainsFile g = load_gains_file(ok);
  CHECK(g.options.contains("a"));
  CHECK_THROWS_WITH(load_gains_file(dir.write("deep.json", with_options_depth(kLimit + 1))), Contains("nested deeper than 128"));
  // The same boundary on already-parsed JSON.
  CHECK_NOTHROW(gains_from_json(json::parse(with_options_depth(kLimit))));
  CHECK_THROWS_WITH(gains_from_json(json::parse(with_options_depth(kLimit + 1))), StartsWith("options: nested deeper"));
}

// Bug: premise bounds (−1e308, 1e308) are finite and ordered, but max − min overflows: every
// membership came out 0 (or NaN) instead of a convex combination. Same for the domain, which
// the β search and the Jacobian box sample as lo + t·(hi − lo).
TEST_CASE("overflowing_range_width_refused", "[regression][badinput][modelfile]") {
  const std::string wide_premise = replace(kTwoRule, R"("min": -2, "max": 2)", R"("min": -1e308, "max": 1e308)");
  CHECK_THROWS_WITH(parse_model(wide_premise, "w.json"), StartsWith("premises[0]: range") && Contains("overflows"));
  const std::string wide_domain = replace(kTwoRule, R"("x2": [-4, 4])", R"("x2": [-1.5e308, 1.5e308])");
  CHECK_THROWS_WITH(parse_model(wide_domain, "w.json"), StartsWith("domain.x2: range") && Contains("overflows"));
  // The widest range that still works does load, and its memberships are a convex combination.
  const std::string widest = replace(kTwoRule, R"("min": -2, "max": 2)", R"("min": -8e307, "max": 8e307)");
  const TSModel m = parse_model(widest, "w.json");
  const Vec h = m.memberships(m.premise_values(Vec::Zero(2)));
  CHECK_THAT(h.sum(), Catch::Matchers::WithinAbs(1.0, 4 * std::numeric_limits<double>::epsilon()));
  CHECK_THAT(h(0), Catch::Matchers::WithinAbs(0.5, 4 * std::numeric_limits<double>::epsilon()));
}

// Bug: "iterations": 4294967297 was read with get<int>() and silently became 1.
TEST_CASE("iterations_beyond_int_refused", "[regression][badinput][gains]") {
  json j = good_gains();
  j["iterations"] = 4294967297LL;
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("iterations: out of range"));
  j["iterations"] = -4294967297LL;
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("iterations: out of range"));
  j["iterations"] = std::numeric_limits<int>::max();
  CHECK(gains_from_json(j).iterations == std::numeric_limits<int>::max());
}

// Bug: a schema_version beyond LLONG_MAX wrapped to a negative number and was reported as
// "not a valid schema version" instead of "newer: upgrade tsobs".
TEST_CASE("huge_schema_version_is_newer", "[regression][badinput][gains]") {
  json j = good_gains();
  j["schema_version"] = std::numeric_limits<unsigned long long>::max();
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("schema_version: the file has schema version 18446744073709551615") &&
                                            Contains("upgrade"));
}

// Syntax errors and numbers that overflow a double used to name only a byte offset or the
// literal; now they name the field being parsed.
TEST_CASE("syntax_errors_name_the_field", "[regression][badinput][modelfile][gains]") {
  CHECK_THROWS_WITH(parse_model(replace(kTwoRule, "-0.8", "NaN"), "t.json"),
                    StartsWith("t.json: not valid JSON (in the value of rules[1].A[0][0])"));
  CHECK_THROWS_WITH(parse_model(replace(kTwoRule, "-0.8", "1e999"), "t.json"),
                    StartsWith("rules[1].A[0][0]: number out of range (1e999 overflows a double)") && Contains("t.json"));
  CHECK_THROWS_WITH(parse_model(replace(kTwoRule, "\"max\": 2", "\"max\": -1e999"), "t.json"),
                    StartsWith("premises[0].max: number out of range (-1e999"));
  // Between a value and the next key no key is current: the path is the enclosing object.
  CHECK_THROWS_WITH(parse_model(replace(kTwoRule, R"("C": [[1, 0]],)", R"("C": [[1, 0]], oops)"), "t.json"),
                    StartsWith("t.json: not valid JSON: parse error"));
  TempDir dir;
  const std::string g = good_gains().dump();
  CHECK_THROWS_WITH(load_gains_file(dir.write("a.json", replace(g, R"("alpha":0.0)", R"("alpha":1e999)"))),
                    StartsWith("alpha: number out of range"));
  CHECK_THROWS_WITH(load_gains_file(dir.write("p.json", replace(g, "[[1.5,", "[[Infinity,"))),
                    Contains("not valid JSON") && Contains("(in the value of P[0][0])"));
}

// A gains file with a key twice was read as the last one (nlohmann's default); the model
// reader already refused that, now the gains reader does too.
TEST_CASE("gains_duplicate_key_refused", "[regression][badinput][gains]") {
  TempDir dir;
  const std::string g = good_gains().dump();
  const std::string dup = replace(g, R"("P":)", R"("P":[[9,0],[0,9]],"P":)");
  CHECK_THROWS_WITH(load_gains_file(dir.write("d.json", dup)), StartsWith("P: duplicate key"));
}

// write_text_file_atomic onto a directory created its temp file in the directory's parent
// ("/" for "/tmp"), wrote everything, then failed at rename(). Now refused before any write.
TEST_CASE("atomic_write_onto_directory_refused_first", "[regression][gains]") {
  TempDir dir;
  const fs::path sub = dir.path / "sub";
  fs::create_directory(sub);
  CHECK_THROWS_WITH(write_text_file_atomic(sub.string(), "x"), StartsWith(sub.string() + ": is a directory"));
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path)) ++entries;
  CHECK(entries == 1);  // only sub: no temp file was ever created beside it
  CHECK(fs::is_empty(sub));
}

// A signal that ends the process while the temporary file of write_text_file_atomic exists
// left ".<name>.tmp-*" behind. SIGXFSZ makes this deterministic: with RLIMIT_FSIZE below the
// text's size, write() raises it while the temp file is open. The child must still die of it
// (the signal is deferred, not swallowed), after the temp file was removed.
TEST_CASE("signal_during_atomic_write_leaves_no_temp_file", "[regression][gains]") {
  TempDir dir;
  const std::string path = (dir.path / "gains.json").string();
  std::ofstream(path) << "previous design\n";
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    struct rlimit no_core{0, 0};
    ::setrlimit(RLIMIT_CORE, &no_core);  // SIGXFSZ dumps core by default
    struct rlimit small{};
    ::getrlimit(RLIMIT_FSIZE, &small);
    small.rlim_cur = 64;
    ::setrlimit(RLIMIT_FSIZE, &small);
    try {
      write_text_file_atomic(path, std::string(4096, 'x'));
    } catch (...) {
    }
    ::_exit(0);  // not reached when the deferred SIGXFSZ is delivered
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));
  if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == SIGXFSZ);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path)) names.push_back(e.path().filename().string());
  CHECK(names == std::vector<std::string>{"gains.json"});
  std::ifstream in(path);
  std::string content;
  std::getline(in, content);
  CHECK(content == "previous design");
}

// Found by fuzz_model_file: a key "a\u0000b" (a NUL, escaped as JSON allows) went raw into the
// message, and what() ended at the NUL: "(in <file>)" and the rest were lost; other control
// characters (ESC ...) reached the terminal. Now messages escape them, and names (printed in
// reports and CSV headers) may not contain them at all.
TEST_CASE("control_characters_in_keys_and_names", "[regression][badinput][modelfile][gains]") {
  const std::string key = replace(kTwoRule, R"("name": "example",)", R"("name": "example", "a\u0000b": 1,)");
  try {
    parse_model(key, "ctl.json");
    FAIL("accepted");
  } catch (const ModelFileError& e) {
    const std::string what = e.what();  // up to the first NUL, as every caller sees it
    CHECK_THAT(what, StartsWith("a\\u0000b: unknown key") && Contains("(in ctl.json)"));
  }
  const std::string dup = replace(kTwoRule, R"("name": "example",)", R"("x\u001b[31m": 1, "x\u001b[31m": 2,)");
  CHECK_THROWS_WITH(parse_model(dup, "ctl.json"), StartsWith("x\\u001B[31m: duplicate key") && Contains("ctl.json"));
  const std::string state = replace(kTwoRule, R"(["x1", "x2"])", R"(["x1\n", "x2"])");
  CHECK_THROWS_WITH(parse_model(state, "ctl.json"), StartsWith("states[0]: name 'x1\\u000A' contains a control character"));
  const std::string premise = replace(kTwoRule, R"("name": "z")", R"("name": "z\t")");
  CHECK_THROWS_WITH(parse_model(premise, "ctl.json"), StartsWith("premises[0].name") && Contains("control character"));
  const std::string name = replace(kTwoRule, R"("name": "example")", R"("name": "ex\u0007ample")");
  CHECK_THROWS_WITH(parse_model(name, "ctl.json"), StartsWith("name: ") && Contains("control character"));

  json g = good_gains();
  g["model_name"] = std::string("fjrm\0x", 6);
  CHECK_THROWS_WITH(gains_from_json(g), StartsWith("model_name: 'fjrm\\u0000x' contains a control character"));
  g = good_gains();
  g[std::string("k\x1b", 2)] = 1;
  CHECK_THROWS_WITH(gains_from_json(g), StartsWith("k\\u001B: unknown key"));
}

// Found by fuzz_gains_file: "G": [[[]]] (a gain with one row and no entries) made self_check
// call validate(n, p = 0, rules), which threw a plain std::invalid_argument "n, p, rules must
// be positive" instead of a GainsFileError naming G[0].
TEST_CASE("gain_without_columns_names_the_field", "[regression][badinput][gains]") {
  json j = good_gains();
  j["G"] = json::parse("[[[]], [[]]]");
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("G[0]: has no columns"));
  CHECK_THROWS_AS(gains_from_json(j), GainsFileError);
  j["G"] = json::parse("[[[1], [0.5]], [[], []]]");
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("G[1]: is 2x0, expected 2x1"));
  j = good_gains();
  j["P"] = json::parse("[[]]");
  CHECK_THROWS_WITH(gains_from_json(j), StartsWith("P: is 1x0, expected 1x1"));
}
