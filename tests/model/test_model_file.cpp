// Model files (docs/design.md §7), the general T-S model and its plant, and the fingerprint.
#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/model_file.hpp"

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <string>

#include <unistd.h>

using namespace tsobs;
using nlohmann::json;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::string source_dir() {
  const char* env = std::getenv("TSOBS_SOURCE_DIR");
  return env ? env : TSOBS_SOURCE_DIR;
}
std::string example(const std::string& name) { return source_dir() + "/examples/" + name; }

// The minimum schema, exactly as given in the issue.
const char* kMinimum = R"({ "name": "example",
  "states": ["x1", "x2"], "inputs": ["u"], "outputs": ["y"],
  "rules": [ { "A": [[-1, 2], [1, -3]], "B": [[0], [1]] },
             { "A": [[-0.8, 1.5], [1.3, -2.7]], "B": [[0], [1]] } ],
  "C": [[1, 0]] })";

json minimum() { return json::parse(kMinimum); }
json with_premise() {
  json j = minimum();
  j["premises"] = json::parse(R"([{"name": "z", "min": -2, "max": 2, "coeffs": {"x1": 1}}])");
  return j;
}
json fjrm() { return json::parse(R"({"plant": "fjrm", "measured": ["x4"]})"); }

/// Expects a ModelFileError whose message starts with `prefix`.
void expect_error(const json& j, const std::string& prefix) {
  INFO("input: " << j.dump());
  try {
    parse_model(j.dump(), "test.json");
    FAIL("accepted; expected an error starting with '" << prefix << "'");
  } catch (const ModelFileError& e) {
    CHECK_THAT(e.what(), StartsWith(prefix));
    CHECK_THAT(e.what(), Contains("test.json"));
  }
}

void expect_text_error(const std::string& text, const std::string& fragment) {
  INFO("input: " << text);
  try {
    parse_model(text, "text.json");
    FAIL("accepted; expected an error containing '" << fragment << "'");
  } catch (const ModelFileError& e) {
    CHECK_THAT(e.what(), Contains(fragment));
    CHECK_THAT(e.what(), Contains("text.json"));
  }
}

std::uint64_t fnv1a64(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

Mat central_jacobian(const Plant& p, const Vec& x, const Vec& u) {
  Mat J(x.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double h = std::cbrt(kEps) * std::max(1.0, std::abs(x(j)));
    Vec xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (p.f(xp, u) - p.f(xm, u)) / (xp(j) - xm(j));
  }
  return J;
}

}  // namespace

TEST_CASE("the minimum schema loads as written", "[unit][modelfile]") {
  const TSModel m = parse_model(kMinimum);
  CHECK(m.name == "example");
  CHECK(m.n() == 2);
  CHECK(m.m() == 1);
  CHECK(m.p() == 1);
  CHECK(m.rules() == 2);
  CHECK(m.outputs == std::vector<std::string>{"y"});
  CHECK(m.A[1](1, 0) == 1.3);
  CHECK(m.B[0](1, 0) == 1.0);
  CHECK(m.C(0, 0) == 1.0);
  CHECK(m.premises.empty());
  CHECK_FALSE(m.domain);
  // Several rules and no premises: designable, not simulable.
  CHECK(m.plant == nullptr);
  CHECK_FALSE(m.premises_measured());
  CHECK_THROWS_AS(m.premise_values(Vec::Zero(2)), std::logic_error);
  CHECK_THROWS_AS(make_ts_plant(m), std::invalid_argument);
  CHECK(m.common_b());
}

TEST_CASE("the examples load", "[unit][modelfile]") {
  const TSModel paper = load_model_file(example("fjrm-paper.json"));
  CHECK(paper.name == "fjrm-paper");
  CHECK(paper.rules() == 16);
  CHECK(paper.outputs == std::vector<std::string>{"x4"});
  // The file's explicit Table 4 domain is the built-in one.
  CHECK(paper.domain->lo == fjrm_paper_domain().lo);
  CHECK(paper.domain->hi == fjrm_paper_domain().hi);
  CHECK(model_fingerprint(paper) == model_fingerprint(make_fjrm_model(FjrmOptions{})));

  const TSModel enc = load_model_file(example("fjrm-encoder.json"));
  CHECK(enc.p() == 2);
  CHECK(enc.C(0, 0) == 1.0);
  CHECK(enc.C(1, 3) == 1.0);

  const TSModel tw = load_model_file(example("fjrm-twist.json"));
  CHECK(tw.n() == 5);
  CHECK(tw.rules() == 16);
  CHECK(tw.C(0, 2) == 1.0);

  const TSModel z2 = load_model_file(example("fjrm-z2.json"));
  CHECK(z2.rules() == 2);
  CHECK(z2.p() == 2);

  const TSModel two = load_model_file(example("two-rule.json"));
  CHECK(two.rules() == 2);
  REQUIRE(two.premises.size() == 1);
  CHECK(two.premises[0].coeffs == Vec::Unit(2, 0));
  CHECK(two.premises[0].depends_on == std::vector<int>{0});
  CHECK(two.domain);
  REQUIRE(two.plant);
  CHECK(two.premises_measured());  // z = x1 and y = x1
  // Same data as the minimum schema plus the premise: same matrices.
  const TSModel mini = parse_model(kMinimum);
  for (int i = 0; i < 2; ++i) CHECK(two.A[i] == mini.A[i]);
}

TEST_CASE("general model: memberships, ts_rhs and the plant's Jacobian", "[unit][modelfile]") {
  const TSModel m = load_model_file(example("two-rule.json"));
  // z = x1 ∈ [-2, 2]: rule 1 Small, rule 2 Big, h_2 = (z + 2)/4.
  Vec x(2);
  x << 1.0, -0.5;
  const Vec u = Vec::Constant(1, 0.25);
  const Vec h = m.memberships(m.premise_values(x));
  CHECK_THAT(h(1), WithinAbs(0.75, kEps));
  CHECK_THAT(h(0), WithinAbs(0.25, kEps));
  const Vec expected = 0.25 * (m.A[0] * x + m.B[0] * u) + 0.75 * (m.A[1] * x + m.B[1] * u);
  CHECK((m.ts_rhs(x, u) - expected).norm() <= 8 * kEps * expected.norm());
  CHECK((m.plant->f(x, u) - expected).norm() <= 8 * kEps * expected.norm());
  // Outside the bounds the premise is clipped: rule 2 alone, and no premise derivative.
  x(0) = 3.0;
  CHECK(m.memberships(m.premise_values(x))(1) == 1.0);
  CHECK((m.plant->jacobian(x, u) - m.A[1]).norm() == 0.0);
  x(0) = -7.0;
  CHECK(m.memberships(m.premise_values(x))(0) == 1.0);

  // Two premises (4 rules, Table 2 order) with random local models: the analytic Jacobian
  // (product rule over the memberships) against central differences. Step ε^(1/3): truncation
  // and rounding both ~1e-10 for these O(1) matrices; the premises stay inside their bounds.
  std::mt19937_64 rng(99);
  std::normal_distribution<double> g(0.0, 1.0);
  TSModel r;
  r.name = "random";
  r.states = {"a", "b", "c"};
  r.inputs = {"u"};
  r.C = Mat::Identity(1, 3);
  for (int i = 0; i < 4; ++i) {
    r.A.push_back(Mat::NullaryExpr(3, 3, [&] { return g(rng); }));
    r.B.push_back(Mat::NullaryExpr(3, 1, [&] { return g(rng); }));
  }
  Premise p1, p2;
  p1.name = "z1";
  p1.min = -5;
  p1.max = 5;
  p1.coeffs = Vec(3);
  p1.coeffs << 1.0, 0.5, 0.0;
  p2.name = "z2";
  p2.min = -4;
  p2.max = 6;
  p2.coeffs = Vec(3);
  p2.coeffs << -1.0, 0.0, 1.0;
  r.premises = {p1, p2};
  REQUIRE_NOTHROW(r.validate());
  const auto plant = make_ts_plant(r);
  std::uniform_real_distribution<double> t(-1.5, 1.5);
  for (int k = 0; k < 100; ++k) {
    const Vec xr = Vec::NullaryExpr(3, [&] { return t(rng); });
    const Vec ur = Vec::Constant(1, t(rng));
    const Mat J = plant->jacobian(xr, ur);
    const Mat Jfd = central_jacobian(*plant, xr, ur);
    CHECK((J - Jfd).cwiseAbs().maxCoeff() <= 1e-7 * std::max(1.0, J.cwiseAbs().maxCoeff()));
    // The premise derivative matters: J differs from the blended Σ h_i A_i.
    const Vec hr = r.memberships(r.premise_values(xr));
    Mat blend = Mat::Zero(3, 3);
    for (int i = 0; i < 4; ++i) blend += hr(i) * r.A[i];
    CHECK((J - blend).norm() > 1e-3);
  }
}

TEST_CASE("TSModel validation and helpers", "[unit][modelfile]") {
  TSModel m = parse_model(kMinimum);
  REQUIRE_NOTHROW(m.validate());
  auto throws_with = [](const TSModel& bad, const std::string& prefix) {
    try {
      bad.validate();
      FAIL("no exception, expected " << prefix);
    } catch (const std::invalid_argument& e) {
      CHECK_THAT(e.what(), StartsWith(prefix));
    }
  };
  TSModel bad = m;
  bad.A[1] = Mat::Zero(2, 3);
  throws_with(bad, "A[1]");
  bad = m;
  bad.B.pop_back();
  throws_with(bad, "B");
  bad = m;
  bad.C = Mat::Zero(1, 3);
  throws_with(bad, "C");
  bad = m;
  bad.A[0](0, 0) = std::numeric_limits<double>::quiet_NaN();
  throws_with(bad, "A[0]");
  bad = m;
  bad.outputs = {"y1", "y2"};
  throws_with(bad, "outputs");
  bad = m;
  bad.states = {"x1", "x1"};
  throws_with(bad, "states[1]");
  bad = m;
  bad.premises.resize(2);
  bad.premises[0].name = "a";
  bad.premises[1].name = "b";
  bad.premises[0].max = bad.premises[1].max = 1.0;
  throws_with(bad, "premises");  // 2 premises need 4 rules
  bad = m;
  bad.premises.resize(1);
  bad.premises[0].name = "a";
  bad.premises[0].min = 1.0;
  bad.premises[0].max = 1.0;
  throws_with(bad, "premises[0]");

  CHECK_THROWS_AS(rule_bit(16, 0, 4), std::invalid_argument);
  CHECK_THROWS_AS(rule_bit(0, 4, 4), std::invalid_argument);

  Box b{Vec::Zero(2), Vec::Ones(2)};
  CHECK(b.contains(Vec::Constant(2, 0.5)));
  CHECK_FALSE(b.contains(Vec::Constant(2, 1.5)));
  CHECK(b.contains(Vec::Constant(2, 1.0 + 1e-9), 1e-8));
  CHECK_FALSE(b.contains(Vec::Constant(2, std::nan(""))));
  CHECK_FALSE(b.contains(Vec::Zero(3)));

  TSModel two = load_model_file(example("two-rule.json"));
  two.C << 0, 1;  // y = x2: the premise z = x1 is no longer measured
  CHECK_FALSE(two.premises_measured());
  two.B[1](0, 0) = 1.0;
  CHECK_FALSE(two.common_b());
}

TEST_CASE("model file bad input: every error names its field", "[badinput][modelfile]") {
  json j;
  j = minimum(); j["rules"][1]["A"] = json::parse("[[1, 2, 3], [4, 5, 6]]");
  expect_error(j, "rules[1].A: row 0 has 3 entries, expected 2");
  j = minimum(); j["rules"][0]["A"] = json::parse("[[1, 2], [4, 5], [7, 8]]");
  expect_error(j, "rules[0].A");
  j = minimum(); j["rules"][0]["A"] = json::parse("[[1, 2], [4]]");
  expect_error(j, "rules[0].A");
  j = minimum(); j["rules"][0]["B"] = json::parse("[[0]]");
  expect_error(j, "rules[0].B");
  j = minimum(); j["rules"][0].erase("B");
  expect_error(j, "rules[0].B");
  j = minimum(); j["rules"][0]["A"][0][1] = "NaN";
  expect_error(j, "rules[0].A[0][1]");
  j = minimum(); j["rules"][1]["A"][1][1] = "inf";
  expect_error(j, "rules[1].A[1][1]");
  j = minimum(); j["rules"][1]["A"][1][1] = "-Infinity";
  expect_error(j, "rules[1].A[1][1]");
  j = minimum(); j["C"][0][0] = "nan";
  expect_error(j, "C[0][0]");
  j = minimum(); j["rules"][0]["A"][0][0] = nullptr;
  expect_error(j, "rules[0].A[0][0]");
  j = minimum(); j["rules"][0]["A"][0][0] = true;
  expect_error(j, "rules[0].A[0][0]");
  j = minimum(); j["C"] = json::parse("[1, 0]");
  expect_error(j, "C: expected an array of rows");
  j = minimum(); j["C"] = json::parse("[[1, 0, 0]]");
  expect_error(j, "C");
  j = minimum(); j.erase("C");
  expect_error(j, "C: missing");
  j = minimum(); j["outputs"] = json::parse(R"(["y", "z"])");
  expect_error(j, "outputs");
  j = minimum(); j["colour"] = "blue";
  expect_error(j, "colour: unknown key");
  j = minimum(); j["rules"][0]["D"] = 1;
  expect_error(j, "rules[0].D: unknown key");
  j = minimum(); j["rules"] = json::array();
  expect_error(j, "rules: empty rule list");
  j = minimum(); j["rules"][0] = 3;
  expect_error(j, "rules[0]");
  j = minimum(); j["states"] = json::parse(R"(["x1", "x1"])");
  expect_error(j, "states[1]");
  j = minimum(); j["states"] = json::array();
  expect_error(j, "states");
  j = minimum(); j.erase("inputs");
  expect_error(j, "inputs: missing");
  j = minimum(); j["name"] = 5;
  expect_error(j, "name");

  j = with_premise(); j["premises"][0]["bogus"] = 1;
  expect_error(j, "premises[0].bogus: unknown key");
  j = with_premise(); j["premises"][0]["coeffs"] = json::parse(R"({"x9": 1})");
  expect_error(j, "premises[0].coeffs.x9");
  j = with_premise(); j["premises"][0]["coeffs"] = json::parse(R"({"x1": 0})");
  expect_error(j, "premises[0].coeffs");
  j = with_premise(); j["premises"][0]["min"] = 2;
  expect_error(j, "premises[0]: min (2) >= max (2)");
  j = with_premise(); j["premises"][0]["max"] = "inf";
  expect_error(j, "premises[0].max");
  j = with_premise(); j["premises"].push_back(json::parse(R"({"name": "w", "min": 0, "max": 1, "coeffs": {"x2": 1}})"));
  expect_error(j, "premises: 2 premise(s) need 2^2 = 4 rules");
  j = with_premise(); j["premises"].push_back(j["premises"][0]);
  expect_error(j, "premises[1].name");
  j = with_premise(); j["premises"][0].erase("coeffs");
  expect_error(j, "premises[0].coeffs: missing");

  j = minimum(); j["domain"] = json::parse(R"({"x1": [0, 1], "x9": [0, 1]})");
  expect_error(j, "domain.x9");
  j = minimum(); j["domain"] = json::parse(R"({"x1": [1, 0], "x2": [0, 1]})");
  expect_error(j, "domain.x1: min (1) >= max (0)");
  j = minimum(); j["domain"] = json::parse(R"({"x1": [0, 1]})");
  expect_error(j, "domain: missing state 'x2'");
  j = minimum(); j["domain"] = json::parse(R"({"x1": [0, "NaN"], "x2": [0, 1]})");
  expect_error(j, "domain.x1[1]");
  j = minimum(); j["input_range"] = json::parse(R"({"v": [0, 1]})");
  expect_error(j, "input_range.v");
  j = minimum(); j["mismatch"] = json::parse(R"({"H": [[1], [0]], "E": [[1, 0]], "X": 1})");
  expect_error(j, "mismatch.X: unknown key");
  j = minimum(); j["mismatch"] = json::parse(R"({"H": [[1]], "E": [[1, 0]]})");
  expect_error(j, "mismatch.H");
  j = minimum(); j["mismatch"] = json::parse(R"({"H": [[1], [0]], "E": [[1, 0]], "beta": -1})");
  expect_error(j, "mismatch.beta");
  j = minimum(); j["jacobian_vertices"] = json::parse("[[[1, 0], [0, 1, 2]]]");
  expect_error(j, "jacobian_vertices[0]");
  j = minimum(); j["beta_required"] = -0.5;
  expect_error(j, "beta_required");
  j = minimum(); j["beta_required"] = "Infinity";
  expect_error(j, "beta_required");

  // The built-in plant form.
  j = fjrm(); j["plant"] = "scara";
  expect_error(j, "plant: unknown plant 'scara'");
  j = fjrm(); j["parameters"] = json::parse(R"({"Jx": 1})");
  expect_error(j, "parameters.Jx: unknown key");
  j = fjrm(); j["parameters"] = json::parse(R"({"Jm": "NaN"})");
  expect_error(j, "parameters.Jm");
  j = fjrm(); j["parameters"] = json::parse(R"({"Jm": -0.1})");
  expect_error(j, "parameters.Jm");
  j = fjrm(); j["domain"] = json::parse(R"({"d12": [0, 1]})");
  expect_error(j, "domain.d12");
  j = fjrm(); j["domain"] = json::parse(R"({"x1": [7, 1]})");
  expect_error(j, "domain.x1");
  j = fjrm(); j["measured"] = json::parse(R"(["x7"])");
  expect_error(j, "measured[0]: unknown state 'x7'");
  j = fjrm(); j["coordinates"] = "twist"; j["measured"] = json::parse(R"(["x1"])");
  expect_error(j, "measured[0]");
  j = fjrm(); j["measured"] = json::parse(R"(["x4", "x4"])");
  expect_error(j, "measured[1]");
  j = fjrm(); j["coordinates"] = "polar";
  expect_error(j, "coordinates");
  j = fjrm(); j["premise_set"] = "paper8";
  expect_error(j, "premise_set");
  j = fjrm(); j["rules"] = json::array();
  expect_error(j, "rules: unknown key");
  j = fjrm(); j["input_range"] = json::parse("[1, -1]");
  expect_error(j, "input_range");

  j = json::array();
  expect_error(j, "(root)");
}

TEST_CASE("model file bad text: not JSON, truncated, not UTF-8, duplicate keys", "[badinput][modelfile]") {
  const std::string text = kMinimum;
  expect_text_error(text.substr(0, text.size() / 2), "not valid JSON");
  expect_text_error(text.substr(0, text.size() / 2), "line");
  expect_text_error("", "not valid JSON");
  expect_text_error(R"({"name": "x", "states": [NaN]})", "not valid JSON");
  expect_text_error("{\"name\": \"caf\xff\"}", "not UTF-8");
  expect_text_error("{\"name\": \"\xe2\x82\"}", "not UTF-8");  // truncated multi-byte sequence
  expect_text_error(R"({"name": "a", "name": "b"})", "name: duplicate key");
  std::string dup = text;
  dup.replace(dup.find("\"B\": [[0], [1]]"), 0, "\"A\": [[0, 0], [0, 0]], ");
  expect_text_error(dup, "rules[0].A: duplicate key");
  // A number too large for a double: nlohmann::json refuses it while parsing, before any field
  // is known, so the message quotes the literal.
  std::string big = text;
  big.replace(big.find("-0.8"), 4, "1e999");
  expect_text_error(big, "1e999");

  // Files: missing, a directory, truncated on disk; messages name the path.
  const auto dir = std::filesystem::temp_directory_path() / ("tsobs-model-file-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string missing = (dir / "nope.json").string();
  CHECK_THROWS_WITH(load_model_file(missing), Contains(missing));
  CHECK_THROWS_AS(load_model_file(dir.string()), ModelFileError);
  const std::string trunc = (dir / "trunc.json").string();
  std::ofstream(trunc) << R"({"name": "x", "states": ["a"], )";
  CHECK_THROWS_WITH(load_model_file(trunc), Contains(trunc) && Contains("not valid JSON"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("model fingerprint: stable, canonical, sensitive to every number", "[unit][modelfile]") {
  CHECK(fnv1a64("") == 0xcbf29ce484222325ULL);  // FNV-1a 64 test vectors
  CHECK(fnv1a64("a") == 0xaf63dc4c8601ec8cULL);

  const TSModel a = parse_model(kMinimum);
  const std::string fp = model_fingerprint(a);
  CHECK(std::regex_match(fp, std::regex("fnv1a64:[0-9a-f]{16}")));
  char expected[32];
  std::snprintf(expected, sizeof expected, "fnv1a64:%016llx",
                static_cast<unsigned long long>(fnv1a64(canonical_model_json(a).dump())));
  CHECK(fp == expected);
  CHECK(model_fingerprint(parse_model(kMinimum)) == fp);

  // Layout, key order and the model's name do not matter.
  json j = minimum();
  j["name"] = "renamed";
  CHECK(model_fingerprint(model_from_json(json::parse(j.dump(4)))) == fp);

  // Any number does, at full precision.
  j = minimum();
  j["rules"][0]["A"][0][1] = std::nextafter(2.0, 3.0);
  CHECK(model_fingerprint(model_from_json(j)) != fp);
  j = minimum();
  j["C"][0][1] = 1e-300;
  CHECK(model_fingerprint(model_from_json(j)) != fp);
  j = minimum();
  j["states"][1] = "x3";
  CHECK(model_fingerprint(model_from_json(j)) != fp);
  CHECK(model_fingerprint(model_from_json(with_premise())) != fp);

  // −0 and +0 are the same model.
  j = minimum();
  j["rules"][0]["B"][0][0] = -0.0;
  CHECK(model_fingerprint(model_from_json(j)) == fp);

  // Built-in plant: parameters, sensors, coordinates and premise set all count.
  const std::string base = model_fingerprint(make_fjrm_model(FjrmOptions{}));
  CHECK(model_fingerprint(make_fjrm_model(FjrmOptions{})) == base);
  FjrmOptions o;
  o.params.k2 = std::nextafter(o.params.k2, 1.0);
  CHECK(model_fingerprint(make_fjrm_model(o)) != base);
  o = FjrmOptions{};
  o.measured = {"x1", "x4"};
  CHECK(model_fingerprint(make_fjrm_model(o)) != base);
  o = FjrmOptions{};
  o.premises = FjrmPremises::Z2;
  CHECK(model_fingerprint(make_fjrm_model(o)) != base);
  o = FjrmOptions{};
  o.domain.hi(3) = 61.0;  // rate bounds do not change the premises but the domain does
  CHECK(model_fingerprint(make_fjrm_model(o)) != base);
}
