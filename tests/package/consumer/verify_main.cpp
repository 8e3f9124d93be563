// The consumer of tests/package's add_subdirectory route: a model file and a committed gains file
// in, verify's proof out, through the public API only (tsobs/model, tsobs/verify). Exit 0 only
// when the verdict is "verified" and the certificate proves the observer; 1 otherwise; 2 on a
// usage or input error.
//
// It links model and verify alone, so that the route's test compiles two libraries, not four (CI
// time); the design pipeline crosses the boundary in the install route's consumer (main.cpp).
// Eigen objects still cross it both ways: the model's and the gains file's matrices are allocated
// by tsobs and copied, grown and freed here; compiled with other vector flags than the libraries,
// this is where an Eigen ABI mismatch aborts ("double free or corruption", docs/design.md §9).
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/certify.hpp"

#include <exception>
#include <iostream>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: consumer_verify MODEL.json GAINS.json\n";
    return 2;
  }
  try {
    const tsobs::TSModel model = tsobs::load_model_file(argv[1]);
    const tsobs::GainsFile gains = tsobs::load_gains_file(argv[2]);
    const tsobs::verify::Certificate c = tsobs::verify::certify(model, gains);
    std::cout << "verdict: " << tsobs::verify::to_string(c.verdict) << "\n"
              << "guarantee: " << c.headline() << "\n"
              << "message: " << c.message << "\n";
    // Copies of tsobs-allocated matrices, resized (reallocated) and freed on this side.
    std::vector<tsobs::Mat> G = gains.G;
    for (tsobs::Mat& g : G) g.conservativeResize(g.rows() + 1, g.cols());
    tsobs::Mat P = gains.P;
    const bool ok = c.verdict == tsobs::verify::Verdict::Verified && c.observer_proved() && P.rows() == model.n();
    std::cout << (ok ? "consumer: verified and proved\n" : "consumer: NOT verified and proved\n");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "consumer_verify: " << e.what() << "\n";
    return 2;
  }
}
