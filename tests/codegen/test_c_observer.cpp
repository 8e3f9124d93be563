// The C generator (tsobs export-c, docs/design.md §12): identifiers, literals, what it refuses.
// The generated code itself is compiled, run and compared with tsobs estimate by
// tests/cli/export_c.sh.

#include "tsobs/codegen/c_observer.hpp"
#include "tsobs/model/c_code.hpp"
#include "tsobs/model/model_file.hpp"

#include <catch2/catch.hpp>

#include <cstdlib>
#include <limits>

using namespace tsobs;
using Catch::Matchers::Contains;

TEST_CASE("C identifiers", "[unit][codegen]") {
  for (const char* ok : {"obs", "fjrm_twist", "_obs", "Obs2", "a"}) CHECK(codegen::is_c_identifier(ok));
  for (const char* bad : {"", "2obs", "my-obs", "double", "static", "__obs", "_Obs", "a b", "../x", "\xc3\xa9t\xc3\xa9"})
    CHECK_FALSE(codegen::is_c_identifier(bad));
  CHECK(codegen::c_identifier_from("fjrm-twist") == "fjrm_twist");
  CHECK(codegen::c_identifier_from("2 rules!") == "m_2_rules");
  CHECK(codegen::c_identifier_from("--") == "observer");
  CHECK(codegen::c_identifier_from("int") == "int_observer");
  for (const char* name : {"fjrm-twist", "2 rules!", "--", "int", "__x__", "\xc3\xa9t\xc3\xa9"})
    CHECK(codegen::is_c_identifier(codegen::c_identifier_from(name)));
}

TEST_CASE("C literals read back as the same number", "[unit][codegen]") {
  const CCode dbl{false}, flt{true};
  for (const double v : {0.1, -0.1, 1.0 / 3.0, 6.283185307179586, 1e-300, -0.0, 0.0, 2.0, 1e22}) {
    std::string s = dbl.literal(v);
    if (s.front() == '(') s = s.substr(1, s.size() - 2);
    CHECK(std::strtod(s.c_str(), nullptr) == v);
    CHECK(s.find_first_of(".eE") != std::string::npos);  // a floating constant, never an int
  }
  CHECK(flt.literal(0.1) == "0.100000001f");
  CHECK(flt.fn("fabs") == "fabsf");
  CHECK_THROWS_WITH(flt.literal(1e300), Contains("--float"));
  CHECK_THROWS(dbl.literal(std::numeric_limits<double>::infinity()));
}

namespace {
/// A plant that cannot write itself as C (premises depend on x1 through an opaque function).
class OpaquePlant final : public Plant {
 public:
  int states() const override { return 2; }
  int inputs() const override { return 1; }
  Vec f(const Vec& x, const Vec& u) const override { return Vec::Constant(2, x(0) + u(0)); }
  Mat jacobian(const Vec&, const Vec&) const override { return Mat::Identity(2, 2); }
  Vec premises(const Vec& x) const override { return Vec::Constant(1, x(0)); }
};
}  // namespace

TEST_CASE("export-c refuses a plant without C source, and bad names or periods", "[unit][codegen]") {
  TSModel m = load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/two-rule.json");
  GainsFile g = load_gains_file(std::string(TSOBS_SOURCE_DIR) + "/tests/badinput/two-rule.gains.json");
  g.model_fingerprint = model_fingerprint(m);
  codegen::CObserverSettings s;
  s.name = "obs";
  s.sample_time = 0.01;
  codegen::CObserverProof proof;
  CHECK_NOTHROW(codegen::generate_c_observer(m, g, proof, s));
  s.name = "2obs";
  CHECK_THROWS_WITH(codegen::generate_c_observer(m, g, proof, s), Contains("--name: '2obs' is not a C identifier"));
  s.name = "obs";
  s.sample_time = -1.0;
  CHECK_THROWS_WITH(codegen::generate_c_observer(m, g, proof, s), Contains("--sample-time"));
  s.sample_time = 0.01;
  m.premises[0].coeffs = Vec();
  m.premises[0].depends_on = {0};
  m.plant = std::make_shared<OpaquePlant>();
  CHECK_THROWS_WITH(codegen::generate_c_observer(m, g, proof, s), Contains("cannot be written as C"));
}
