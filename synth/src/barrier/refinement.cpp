#include "refinement.hpp"

namespace tsobs::synth::barrier {

Vec refined_solve(LinearSystem& sys, const Vec& b, int steps) {
  Vec x = sys.solve(b);
  for (int it = 0; it < steps && x.allFinite(); ++it) {
    const Vec r = b - sys.multiply(x);
    if (!(r.lpNorm<Eigen::Infinity>() > 0.0)) break;
    const Vec dx = sys.solve(r);
    if (!dx.allFinite()) break;
    x += dx;
  }
  return x;
}

}  // namespace tsobs::synth::barrier
