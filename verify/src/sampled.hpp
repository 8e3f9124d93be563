#pragma once
// simulate --sample-time (docs/design.md §12): the plant in continuous time, the observer as the
// discrete map at the samples. Private to verify/: simulate() calls it in place of the joint ODE.

#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/verify/simulate.hpp"

#include <functional>
#include <vector>

namespace tsobs::verify::detail {

/// Runs plant and discrete observer through `samples` (t_k = k·T from 0; a last sample closer
/// than T to its predecessor is dropped: the observer only advances by whole periods). Over each
/// period the plant x' = f(x, u_k) is integrated by Dormand–Prince (`os`) with the input held at
/// u_k = input(t_k), as a controller's zero-order hold applies it; the observer takes
/// x̂_{k+1} = step(x̂_k, u_k, C x(t_k)). The result stacks z = (x, x̂) per sample like the joint
/// ODE of the continuous simulation; `stop(t, z)` ends the run (blow-up) with finite = false.
/// `noise` (empty, or one vector per sample): the measurement noise v_k, the observer taking
/// y_k = C x(t_k) + v_k.
OdeResult integrate_sampled(const std::function<Vec(const Vec&, const Vec&)>& plant, const DiscreteObserver& observer,
                            const std::function<Vec(double)>& input, const Vec& z0, const std::vector<double>& samples,
                            const OdeSettings& os, const std::function<bool(double, const Vec&)>& stop,
                            const std::vector<Vec>& noise = {});

}  // namespace tsobs::verify::detail
