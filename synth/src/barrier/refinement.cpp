#include "refinement.hpp"

namespace tsobs::synth::barrier {
namespace {

constexpr int kRefinements = 2;

}  // namespace

Vec refined_solve(LinearSystem& sys, const Vec& b) {
  Vec x = sys.solve(b);
  for (int it = 0; it < kRefinements && x.allFinite(); ++it) {
    const Vec r = b - sys.multiply(x);
    if (!(r.lpNorm<Eigen::Infinity>() > 0.0)) break;
    const Vec dx = sys.solve(r);
    if (!dx.allFinite()) break;
    x += dx;
  }
  return x;
}

}  // namespace tsobs::synth::barrier
