// Certified ranges by branch and bound on interval enclosures (range_bound.hpp, docs/design.md §11).
#include "tsobs/model/range_bound.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cmath>
#include <queue>
#include <random>
#include <stdexcept>

namespace tsobs {

void RangeSettings::validate() const {
  if (!(rel_tolerance > 0.0 && rel_tolerance < 1.0))
    throw std::invalid_argument("range setting 'rel_tolerance' must be in (0, 1), got " + fmt(rel_tolerance));
  if (max_boxes < 1) throw std::invalid_argument("range setting 'max_boxes' must be >= 1, got " + std::to_string(max_boxes));
  if (samples < 0) throw std::invalid_argument("range setting 'samples' must be >= 0, got " + std::to_string(samples));
}

namespace {

struct Node {
  std::vector<Interval> box;
  double key;  ///< the end being refined (negated lower end for the minimum)
  bool operator<(const Node& o) const { return key < o.key; }
};

class Search {
 public:
  Search(const Tape& g, const std::vector<Interval>& box, RangeResult& out) : g_(g), out_(out) {
    for (int v : g.variables())
      if (v < 0 || v >= static_cast<int>(box.size()))
        throw std::invalid_argument("certified_range: the box has " + std::to_string(box.size()) +
                                    " variables, the expression uses variable " + std::to_string(v));
    box_ = box;
    point_.resize(box.size());
    for (std::size_t i = 0; i < box.size(); ++i) point_[i] = box[i].mid();
  }

  /// The point value at v, folded into the inner estimate.
  void sample(const std::vector<double>& v) {
    const double y = g_.eval(v.data());
    if (!std::isfinite(y)) return;
    if (!(y >= out_.sampled_lo)) {
      out_.sampled_lo = y;
      out_.argmin = Eigen::Map<const Vec>(v.data(), static_cast<Eigen::Index>(v.size()));
    }
    if (!(y <= out_.sampled_hi)) {
      out_.sampled_hi = y;
      out_.argmax = Eigen::Map<const Vec>(v.data(), static_cast<Eigen::Index>(v.size()));
    }
  }
  void sample_centre(const std::vector<Interval>& b) {
    std::vector<double> c = point_;
    for (int v : g_.variables()) c[static_cast<std::size_t>(v)] = b[static_cast<std::size_t>(v)].mid();
    sample(c);
  }

  void seed_samples(const RangeSettings& s) {
    const auto& vars = g_.variables();
    sample_centre(box_);
    if (vars.size() <= 10) {  // the corners: the extremes of monotone pieces
      for (unsigned mask = 0; mask < (1u << vars.size()); ++mask) {
        std::vector<double> c = point_;
        for (std::size_t k = 0; k < vars.size(); ++k) {
          const Interval& b = box_[static_cast<std::size_t>(vars[k])];
          c[static_cast<std::size_t>(vars[k])] = (mask >> k) & 1u ? b.hi : b.lo;
        }
        sample(c);
      }
    }
    std::mt19937_64 rng(s.seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < s.samples; ++i) {
      std::vector<double> c = point_;
      for (int v : vars) {
        const Interval& b = box_[static_cast<std::size_t>(v)];
        c[static_cast<std::size_t>(v)] = std::min(b.hi, b.lo + u(rng) * (b.hi - b.lo));
      }
      sample(c);
    }
  }

  /// Refines one end (upper when `upper`); returns the certified end and whether it converged.
  std::pair<double, bool> refine(bool upper, const RangeSettings& s) {
    auto end_of = [&](const Interval& r) { return upper ? r.hi : -r.lo; };
    std::priority_queue<Node> q;
    const Interval r0 = g_.eval(box_.data());
    ++out_.boxes;
    if (!r0.bounded()) return {upper ? r0.hi : r0.lo, false};
    q.push({box_, end_of(r0)});
    for (int used = 1;;) {
      const Node top = q.top();
      const double best = upper ? out_.sampled_hi : -out_.sampled_lo;
      const double width = std::isfinite(out_.sampled_hi - out_.sampled_lo) ? out_.sampled_hi - out_.sampled_lo : 0.0;
      const double tol = s.rel_tolerance * width + 8.0 * 2.220446049250313e-16 * std::abs(best) + 1e-300;
      if (top.key - best <= tol) return {upper ? top.key : -top.key, true};
      if (used >= s.max_boxes) return {upper ? top.key : -top.key, false};
      q.pop();
      // Bisect the widest side (relative to the whole box) among the variables g uses.
      int split = -1;
      double widest = -1.0;
      for (int v : g_.variables()) {
        const double full = box_[static_cast<std::size_t>(v)].width();
        const double w = full > 0.0 ? top.box[static_cast<std::size_t>(v)].width() / full : 0.0;
        if (w > widest) {
          widest = w;
          split = v;
        }
      }
      if (split < 0 || !(widest > 0.0)) return {upper ? top.key : -top.key, false};
      const Interval side = top.box[static_cast<std::size_t>(split)];
      const double m = side.mid();
      if (!(m > side.lo && m < side.hi)) return {upper ? top.key : -top.key, false};  // cannot split further
      for (const Interval half : {Interval(side.lo, m), Interval(m, side.hi)}) {
        Node child{top.box, 0.0};
        child.box[static_cast<std::size_t>(split)] = half;
        const Interval r = g_.eval(child.box.data());
        ++out_.boxes;
        ++used;
        sample_centre(child.box);
        if (!r.bounded()) return {upper ? r.hi : r.lo, false};
        child.key = end_of(r);
        q.push(std::move(child));
      }
    }
  }

 private:
  const Tape& g_;
  RangeResult& out_;
  std::vector<Interval> box_;
  std::vector<double> point_;
};

}  // namespace

RangeResult certified_range(const Tape& g, const std::vector<Interval>& box, const RangeSettings& settings) {
  settings.validate();
  RangeResult out;
  for (std::size_t i = 0; i < box.size(); ++i)
    if (!box[i].bounded()) throw std::invalid_argument("certified_range: box side " + std::to_string(i) + " is not bounded");
  Search s(g, box, out);
  s.seed_samples(settings);
  const auto [hi, hi_ok] = s.refine(true, settings);
  const auto [lo, lo_ok] = s.refine(false, settings);
  out.certified = Interval(lo, hi);
  // The certified ends enclose every attained value; rounding in the point evaluation (not
  // enclosed) can put a sampled value a few ulps outside, so the certified range is widened to
  // cover the samples too — the samples are values of the same function.
  if (out.certified.bounded()) out.certified = hull(out.certified, Interval(out.sampled_lo, out.sampled_hi));
  out.converged = hi_ok && lo_ok;
  return out;
}

}  // namespace tsobs
