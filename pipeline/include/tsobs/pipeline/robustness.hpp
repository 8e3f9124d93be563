#pragma once
// How far each physical parameter can move with a design still proved (docs/design.md §11): one
// parameter at a time, the model rebuilt with the changed value (parameters.hpp) and the same
// gains re-proved by verify::certify on its rules (CertifySettings::other_model).
//
// "Proved" at a value means: verify's verdict is "verified" on the rebuilt model — every LMI
// block of the condition at the perturbed rules (or Jacobian vertices), with the same P and G_i
// — and, when the design's guarantee covered the observer, it still does with the rebuilt
// model's own certified numbers (its β bound, its Jacobian box, its premises' measurability).
// The search runs on the grid of max_relative·2^-bisection_steps in each direction: the whole
// range, then doubling up from the finest step until a change is not proved, then a bisection of
// that octave (the ends a bisection of [0, max_relative] finds); each reported end is a value
// that was itself re-proved. Values in between are not each proved:
// the set of proved values is not shown to be an interval.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/certify.hpp"

#include <string>
#include <vector>

namespace tsobs::pipeline {

struct RobustnessSettings {
  /// Largest relative change searched in each direction, in (0, 1]: 1 = down to 0 and up to twice.
  double max_relative = 1.0;
  /// Grid steps per direction: the ends are found to max_relative·2^-steps.
  int bisection_steps = 10;
  /// Wall-clock budget for all parameters [s]; what is left unsearched is reported as such.
  double time_limit_s = 30.0;
  /// Threads for the searches (one per parameter and direction at a time); 0: every core. The
  /// margins do not depend on it (each search is a bisection of its own).
  int threads = 0;
  void validate() const;
};

struct ParameterMargin {
  std::string name;
  double value = 0.0;
  /// Largest relative decrease and increase found proved (fractions, >= 0), re-proved there.
  double down = 0.0, up = 0.0;
  /// The search reached max_relative proved (the margin may be larger).
  bool down_at_limit = false, up_at_limit = false;
  /// The first value found not proved in each direction, and why ("", when at the limit).
  std::string down_reason, up_reason;
};

struct Robustness {
  std::vector<ParameterMargin> parameters;
  bool observer = false;  ///< the observer guarantee was required too (the design's covered it)
  bool complete = true;   ///< every parameter searched within the time limit
  double time_s = 0.0;
  int proofs = 0;         ///< re-proofs run
};

/// Empty when the model has no physical parameters. The gains must be verified on `model`.
Robustness parameter_robustness(const TSModel& model, const GainsFile& gains, const verify::CertifySettings& certify,
                                const RobustnessSettings& settings = {});

}  // namespace tsobs::pipeline
