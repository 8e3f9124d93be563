// Gains file schema v1 and the atomic write (docs/design.md §7, docs/gains-file.md).
#include "tsobs/model/gains_file.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

using namespace tsobs;
using nlohmann::json;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace fs = std::filesystem;

namespace {

/// A fresh directory, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "tsobs-gains-XXXXXX").string();
    REQUIRE(::mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::permissions(path, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  int entries() const { return static_cast<int>(std::distance(fs::directory_iterator(path), fs::directory_iterator())); }
};

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_raw(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

/// A plausible design: n = 6, p = 2, 16 rules.
GainsFile sample() {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  GainsFile f;
  f.tool_version = "0.1.0";
  f.model_name = "fjrm-encoder";
  f.model_fingerprint = "fnv1a64:0123456789abcdef";
  f.condition = "lipschitz";
  f.objective = "max-beta";
  f.options = {{"bound_p", 1e4}, {"epsilon", 1e-6}, {"backend", {{"mu_strategy", "adaptive"}}}};
  const Mat R = Mat::NullaryExpr(6, 6, [&] { return g(rng); });
  f.P = R * R.transpose() + Mat::Identity(6, 6);
  f.P = 0.5 * (f.P + f.P.transpose()).eval();
  for (int i = 0; i < 16; ++i) f.G.push_back(Mat::NullaryExpr(6, 2, [&] { return 1e3 * g(rng); }));
  f.alpha = 0.25;
  f.beta = 0.123456789012345678;
  f.beta_required = 1.1e-3;
  // beta_required_lower and cond_P left NaN: not computed.
  f.margin = 1.0 / 3.0;
  f.verdict = "verified";
  f.backend = "ipopt";
  f.solve_time_s = 0.43;
  f.total_time_s = 0.5;
  f.iterations = 37;
  f.active_bounds = {"P <= kappa_P I"};
  return f;
}

void check_equal(const GainsFile& a, const GainsFile& b) {
  CHECK(a.schema_version == b.schema_version);
  CHECK(a.tool_version == b.tool_version);
  CHECK(a.model_name == b.model_name);
  CHECK(a.model_fingerprint == b.model_fingerprint);
  CHECK(a.condition == b.condition);
  CHECK(a.objective == b.objective);
  CHECK(a.options == b.options);
  CHECK(a.P == b.P);  // bit-exact: doubles are written shortest-round-trip
  REQUIRE(a.G.size() == b.G.size());
  for (std::size_t i = 0; i < a.G.size(); ++i) CHECK(a.G[i] == b.G[i]);
  CHECK(a.common_gain == b.common_gain);
  auto same = [](double x, double y) { return (std::isnan(x) && std::isnan(y)) || x == y; };
  CHECK(same(a.alpha, b.alpha));
  CHECK(same(a.beta, b.beta));
  CHECK(same(a.beta_required, b.beta_required));
  CHECK(same(a.beta_required_lower, b.beta_required_lower));
  CHECK(same(a.margin, b.margin));
  CHECK(same(a.cond_P, b.cond_P));
  CHECK(a.verdict == b.verdict);
  CHECK(a.backend == b.backend);
  CHECK(a.solve_time_s == b.solve_time_s);
  CHECK(a.total_time_s == b.total_time_s);
  CHECK(a.iterations == b.iterations);
  CHECK(a.active_bounds == b.active_bounds);
}

void expect_error(const json& j, const std::string& prefix) {
  INFO("input: " << j.dump().substr(0, 300));
  try {
    gains_from_json(j);
    FAIL("accepted; expected an error starting with '" << prefix << "'");
  } catch (const GainsFileError& e) {
    CHECK_THAT(e.what(), StartsWith(prefix));
  }
}

}  // namespace

TEST_CASE("gains file round trip, NaN as null", "[unit][gains]") {
  const GainsFile g = sample();
  REQUIRE_NOTHROW(g.validate(6, 2, 16));
  const json j = gains_to_json(g);
  CHECK(j["schema_version"] == kGainsSchemaVersion);
  CHECK(j["beta_required_lower"].is_null());
  CHECK(j["cond_P"].is_null());
  CHECK(j["P"].is_array());
  CHECK(j["P"][0].is_array());  // arrays of rows
  check_equal(gains_from_json(j), g);
  check_equal(gains_from_json(json::parse(j.dump(2))), g);

  TempDir dir;
  const std::string path = dir.file("gains.json");
  write_gains_file_atomic(path, g);
  check_equal(load_gains_file(path), g);
  CHECK(dir.entries() == 1);  // no temp file left behind

  // A common gain (dmvt).
  GainsFile c = sample();
  c.condition = "dmvt";
  c.objective = "max-alpha";
  c.common_gain = true;
  c.G.resize(1);
  c.beta = std::nan("");
  REQUIRE_NOTHROW(c.validate(6, 2, 16));
  write_gains_file_atomic(path, c);
  check_equal(load_gains_file(path), c);
  CHECK(dir.entries() == 1);
}

TEST_CASE("gains file validate(n, p, rules) names the field", "[badinput][gains]") {
  const GainsFile g = sample();
  auto throws_with = [](const GainsFile& f, int n, int p, int r, const std::string& prefix) {
    try {
      f.validate(n, p, r);
      FAIL("no exception, expected " << prefix);
    } catch (const GainsFileError& e) {
      CHECK_THAT(e.what(), StartsWith(prefix));
    }
  };
  throws_with(g, 5, 2, 16, "P");
  throws_with(g, 6, 1, 16, "G[0]");
  throws_with(g, 6, 2, 2, "G");
  GainsFile b = g;
  b.P(0, 1) += 1e-6;
  throws_with(b, 6, 2, 16, "P: not symmetric");
  b = g;
  b.G[3](0, 0) = std::nan("");
  throws_with(b, 6, 2, 16, "G[3]");
  b = g;
  b.alpha = -1.0;
  throws_with(b, 6, 2, 16, "alpha");
  b = g;
  b.beta = -1.0;
  throws_with(b, 6, 2, 16, "beta");
  b = g;
  b.condition = "robust";
  throws_with(b, 6, 2, 16, "condition");
  b = g;
  b.verdict = "probably";
  throws_with(b, 6, 2, 16, "verdict");
  b = g;
  b.model_fingerprint = "sha1:abc";
  throws_with(b, 6, 2, 16, "model_fingerprint");
  CHECK_THROWS_AS(g.validate(0, 2, 16), std::invalid_argument);
}

TEST_CASE("gains file: newer or missing schema version refused", "[badinput][gains]") {
  json j = gains_to_json(sample());
  j["schema_version"] = kGainsSchemaVersion + 1;
  j["some_new_field"] = 1;  // a newer file: the version message comes first
  try {
    gains_from_json(j);
    FAIL("newer schema accepted");
  } catch (const GainsFileError& e) {
    CHECK_THAT(e.what(), StartsWith("schema_version"));
    CHECK_THAT(e.what(), Contains("upgrade"));
  }
  j = gains_to_json(sample());
  j.erase("schema_version");
  expect_error(j, "schema_version: missing");
  j["schema_version"] = "1";
  expect_error(j, "schema_version");
  j["schema_version"] = 0;
  expect_error(j, "schema_version");
}

TEST_CASE("gains file: corrupt content refused naming the field", "[badinput][gains]") {
  const json good = gains_to_json(sample());
  json j;
  j = good; j["P"][0][1] = "oops";
  expect_error(j, "P[0][1]");
  j = good; j["P"][2][2] = nullptr;
  expect_error(j, "P[2][2]");
  j = good; j["P"][5] = json::array({1.0, 2.0});
  expect_error(j, "P: row 5 has 2 entries, expected 6");
  j = good; j["P"] = json::array({1.0, 2.0});
  expect_error(j, "P: expected an array of rows");
  j = good; j["P"][0][1] = 12345.0;
  expect_error(j, "P: not symmetric");
  j = good; j.erase("G");
  expect_error(j, "G: missing");
  j = good; j["G"][5] = json::parse("[[1, 2]]");
  expect_error(j, "G[5]");
  j = good; j["G"] = json::array();
  expect_error(j, "G");
  j = good; j["alpha"] = nullptr;
  expect_error(j, "alpha");
  j = good; j["beta"] = "NaN";
  expect_error(j, "beta");
  j = good; j["condition"] = "robust";
  expect_error(j, "condition");
  j = good; j["common_gain"] = "yes";
  expect_error(j, "common_gain");
  j = good; j["iterations"] = 1.5;
  expect_error(j, "iterations");
  j = good; j["gains"] = 1;
  expect_error(j, "gains: unknown key");
  j = good; j.erase("model_fingerprint");
  expect_error(j, "model_fingerprint: missing");
  expect_error(json::array(), "(root)");

  // On disk: truncated and garbage files name the path.
  TempDir dir;
  const std::string text = good.dump(2);
  const std::string trunc = dir.file("trunc.json");
  write_raw(trunc, text.substr(0, text.size() - 40));
  CHECK_THROWS_WITH(load_gains_file(trunc), Contains(trunc) && Contains("not valid JSON"));
  CHECK_THROWS_AS(load_gains_file(trunc), GainsFileError);
  const std::string bad = dir.file("bad.json");
  json k = good;
  k["G"][0][0][0] = "x";
  write_raw(bad, k.dump());
  CHECK_THROWS_WITH(load_gains_file(bad), StartsWith("G[0][0][0]") && Contains(bad));
  CHECK_THROWS_AS(load_gains_file(dir.file("missing.json")), GainsFileError);
}

TEST_CASE("atomic write never clobbers the existing file", "[unit][gains]") {
  TempDir dir;
  const std::string path = dir.file("gains.json");
  const std::string old = "previous design\n";
  write_raw(path, old);
  ::chmod(path.c_str(), 0640);
  const GainsFile g = sample();

  SECTION("write fails midway (file size limit): old file intact, no temp left") {
    // RLIMIT_FSIZE makes write() fail with EFBIG after 64 bytes — also as root, where
    // permission bits do not stop a write. SIGXFSZ would kill the process: ignore it here.
    struct rlimit saved{};
    REQUIRE(::getrlimit(RLIMIT_FSIZE, &saved) == 0);
    auto* previous = std::signal(SIGXFSZ, SIG_IGN);
    struct rlimit small = saved;
    small.rlim_cur = 64;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
    bool threw = false;
    std::string message;
    try {
      write_gains_file_atomic(path, g);
    } catch (const std::runtime_error& e) {
      threw = true;
      message = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &saved);
    std::signal(SIGXFSZ, previous);
    CHECK(threw);
    CHECK_THAT(message, Contains(path));
    CHECK(read(path) == old);
    CHECK(dir.entries() == 1);
  }

  SECTION("unwritable directory") {
    if (::geteuid() == 0) {
      WARN("running as root: directory permissions do not stop writes; covered by the size-limit section");
    } else {
      ::chmod(dir.path.c_str(), 0500);
      CHECK_THROWS_AS(write_gains_file_atomic(path, g), std::runtime_error);
      ::chmod(dir.path.c_str(), 0700);
      CHECK(read(path) == old);
      CHECK(dir.entries() == 1);
    }
  }

  SECTION("missing directory, or the target is a directory") {
    const std::string nodir = dir.file("no/such/dir/gains.json");
    CHECK_THROWS_WITH(write_gains_file_atomic(nodir, g), Contains(nodir));
    const std::string sub = dir.file("sub");
    fs::create_directory(sub);
    write_raw(sub + "/keep", "x");
    CHECK_THROWS_AS(write_gains_file_atomic(sub, g), std::runtime_error);
    CHECK(fs::is_directory(sub));
    CHECK(read(sub + "/keep") == "x");
    CHECK(dir.entries() == 2);  // gains.json and sub, no temp file
    CHECK(read(path) == old);
  }

  SECTION("an inconsistent design is never written") {
    GainsFile bad = g;
    bad.P(0, 0) = std::nan("");
    CHECK_THROWS_WITH(write_gains_file_atomic(path, bad), Contains(path) && Contains("P"));
    bad = g;
    bad.model_name = "caf\xff";  // not UTF-8: cannot be serialised
    CHECK_THROWS_AS(write_gains_file_atomic(path, bad), std::runtime_error);
    CHECK(read(path) == old);
    CHECK(dir.entries() == 1);
  }

  SECTION("success replaces the file and keeps its permissions") {
    write_gains_file_atomic(path, g);
    check_equal(load_gains_file(path), g);
    struct stat st{};
    REQUIRE(::stat(path.c_str(), &st) == 0);
    CHECK((st.st_mode & 07777) == 0640);
    write_text_file_atomic(path, "text\n");
    CHECK(read(path) == "text\n");
    CHECK(dir.entries() == 1);
  }
}
