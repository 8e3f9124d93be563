// The consumer of tests/package: a model file in, an observer design out, through the public API
// only (tsobs/model/model_file.hpp, tsobs/pipeline/design_pipeline.hpp). Exit 0 only when the run
// finished, verify's verdict is "verified" and the certificate proves the observer (no
// assumption); 1 otherwise; 2 on a usage or input error.
//
// Eigen objects cross the library boundary both ways here: the model's matrices are allocated by
// tsobs (load_model_file) and freed by this program; the gains are copied, grown and freed here;
// a matrix made here is handed to tsobs (rule count check below). Compiled with other vector
// flags than the libraries, this is where an Eigen ABI mismatch aborts ("double free or
// corruption", docs/design.md §9).
#include "tsobs/model/model_file.hpp"
#include "tsobs/pipeline/design_pipeline.hpp"

#include <exception>
#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: consumer MODEL.json\n";
    return 2;
  }
  try {
    const tsobs::TSModel model = tsobs::load_model_file(argv[1]);

    tsobs::pipeline::Settings settings;
    settings.design.condition = tsobs::Condition::Dmvt;
    settings.design.objective = tsobs::synth::Objective::MaxAlpha;
    settings.solver.time_limit_s = 300.0;
    const tsobs::pipeline::Result r = tsobs::pipeline::run_design(model, settings);

    std::cout << "outcome: " << tsobs::pipeline::to_string(r.outcome) << "\n"
              << "backend: " << r.backend << "\n"
              << "verdict: " << tsobs::verify::to_string(r.verdict) << "\n"
              << "guarantee: " << r.certificate.headline() << "\n"
              << "message: " << r.message << "\n";
    if (!r.gains) {
      std::cout << "no design\n";
      return 1;
    }
    // Copies of tsobs-allocated matrices, resized (reallocated) and freed on this side.
    std::vector<tsobs::Mat> gains = r.gains->G;
    for (tsobs::Mat& G : gains) G.conservativeResize(G.rows() + 1, G.cols());
    tsobs::Mat P = r.gains->P;
    std::cout << "alpha: " << r.gains->alpha << "\n"
              << "P: " << P.rows() << "x" << P.cols() << ", gains: " << gains.size() << "\n"
              << "margin: " << r.certificate.margin << "\n"
              << "total time [s]: " << r.timings.total_s << "\n";

    const bool ok = r.finished && r.verified() && r.point_verified && r.observer_proved &&
                    r.certificate.observer_proved() && P.rows() == model.n() && r.gains->alpha > 0.0;
    std::cout << (ok ? "consumer: verified and proved\n" : "consumer: NOT verified and proved\n");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "consumer: " << e.what() << "\n";
    return 2;
  }
}
