// The consumer of tests/package's add_subdirectory route: a model file and a committed gains file
// in, through the public API of tsobs/model only. Exit 0 only when the gains file belongs to the
// model (fingerprint and dimensions), survives a JSON round trip bit for bit, and the model's
// sensors pass the detectability screen; 1 otherwise; 2 on a usage or input error.
//
// It links the model library alone, so that the route's test compiles one library (CI time);
// the install route's consumer (main.cpp) designs with the pipeline and has verify prove it.
// Eigen objects still cross the boundary both ways: the model's, the gains file's and the
// detectability report's matrices are allocated by tsobs and copied, grown and freed here;
// compiled with other vector flags than the library, this is where an Eigen ABI mismatch aborts
// ("double free or corruption", docs/design.md §9).
#include "tsobs/model/detectability.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"

#include <exception>
#include <iostream>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: consumer_model MODEL.json GAINS.json\n";
    return 2;
  }
  try {
    const tsobs::TSModel model = tsobs::load_model_file(argv[1]);
    const tsobs::GainsFile gains = tsobs::load_gains_file(argv[2]);
    bool ok = true;
    auto check = [&](bool pass, const char* what) {
      std::cout << (pass ? "ok: " : "FAILED: ") << what << "\n";
      ok = ok && pass;
    };
    check(gains.model_fingerprint == tsobs::model_fingerprint(model), "the gains file's fingerprint is the model's");
    check(gains.P.rows() == model.n() && gains.P.cols() == model.n(), "P is n x n");
    bool dims = !gains.G.empty();
    for (const tsobs::Mat& g : gains.G) dims = dims && g.rows() == model.n() && g.cols() == model.p();
    check(dims, "every G_i is n x p");
    const tsobs::GainsFile back = tsobs::gains_from_json(tsobs::gains_to_json(gains));
    bool same = back.P == gains.P && back.G.size() == gains.G.size();
    for (std::size_t i = 0; same && i < gains.G.size(); ++i) same = back.G[i] == gains.G[i];
    check(same, "the JSON round trip gives the same P and G_i bit for bit");
    const tsobs::DetectabilityReport d = tsobs::analyze_detectability(model);
    check(d.detectable, "the model's sensors pass the detectability screen");
    // Copies of tsobs-allocated matrices, resized (reallocated) and freed on this side.
    std::vector<tsobs::Mat> G = gains.G;
    for (tsobs::Mat& g : G) g.conservativeResize(g.rows() + 1, g.cols());
    tsobs::Mat V = d.common_unobservable_basis;
    V.conservativeResize(V.rows() + 1, V.cols() + 1);
    std::vector<tsobs::Mat> A = model.A;
    for (tsobs::Mat& a : A) a = (a * gains.P).eval();
    std::cout << (ok ? "consumer: the gains file checks against the model\n" : "consumer: NOT consistent\n");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "consumer_model: " << e.what() << "\n";
    return 2;
  }
}
