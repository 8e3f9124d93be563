#pragma once
// Certified range of a compiled expression over a box (docs/design.md §11): branch and bound on
// interval enclosures (Moore–Skelboe), with the point values met on the way as the inner
// estimate.
//
//   certified  [lo, hi] ⊇ {g(v) : v in the box}: the minimum over the leaf boxes of their
//              interval lower ends, the maximum of their upper ends (interval.hpp rounds outwards);
//   sampled    the smallest and largest g at points actually evaluated (box centres, the box's
//              corners when there are at most 2^10, and seeded random points): attained values,
//              so sampled ⊆ the true range ⊆ certified.
// The search bisects the box with the largest upper (lower) end along its widest side among the
// variables g uses, until that end is within `tolerance` of the best attained value or the box
// budget is spent; a spent budget leaves a wider range, never a wrong one.

#include "tsobs/model/expression.hpp"
#include "tsobs/model/ts_model.hpp"

#include <limits>

namespace tsobs {

struct RangeSettings {
  /// Stop refining an end when it is within rel_tolerance·(sampled width) + 8·ε·|value| of the
  /// best attained value; 1e-6: the memberships and vertices move by that relative amount, far
  /// below anything the LMI margins resolve.
  double rel_tolerance = 1e-6;
  /// Boxes evaluated per end (each costs one interval and one point evaluation of the tape).
  int max_boxes = 4000;
  /// Random points added to the inner estimate (std::mt19937_64 seeded with `seed`).
  int samples = 64;
  unsigned long long seed = 1;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct RangeResult {
  Interval certified;  ///< encloses the range (whole line when the enclosure is unbounded)
  double sampled_lo = std::numeric_limits<double>::quiet_NaN();
  double sampled_hi = std::numeric_limits<double>::quiet_NaN();
  Vec argmin, argmax;  ///< where sampled_lo and sampled_hi were attained
  int boxes = 0;       ///< interval evaluations, both ends
  bool converged = false;  ///< both ends reached the tolerance within the budget
};

/// The range of `g` over `box` (one interval per variable of the tape's space; the tape reads
/// only its own variables).
RangeResult certified_range(const Tape& g, const std::vector<Interval>& box, const RangeSettings& settings = {});

}  // namespace tsobs
