#pragma once
// The observer of a gains file, as a right-hand side x̂' = F(x̂, u, y) (docs/design.md §2). One
// definition for the continuous simulation (simulate.hpp), the discrete observer of every sampled
// use (discrete_observer.hpp: estimate, simulate --sample-time, the certificate's map) and the
// generated C code, which repeats its arithmetic operation by operation (docs/design.md §12).
//
//   fuzzy (Eq 30)   F = Σ_i h_i(ẑ) (A_i x̂ + B_i u + G_i (y − C x̂)),  ẑ = z(x̂), or, when the
//                   premises are measured (TSModel::premises_measured), ẑ = z(x̂ + C⁺(y − C x̂))
//                   = z(x): the premise point has the measured output exactly;
//   common gain     F = f(x̂, u) + G (y − C x̂)  (dmvt, Zemouche et al. 2008).
//
// The sums are explicit loops in a fixed order (no Eigen products, whose vectorised summation
// order depends on the build): the generated C code performs the same IEEE operations in the same
// order, so both give the same bits.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"

namespace tsobs::verify {

enum class ObserverForm {
  Fuzzy,                ///< Eq 30: per-rule gains, memberships of ẑ
  CommonGainNonlinear,  ///< dmvt: x̂' = f(x̂, u) + G(y − Cx̂)
};

class Observer {
 public:
  /// Checks the gains against the model (dimensions, one common gain for dmvt) and that what
  /// the form needs exists (memberships for a multi-rule fuzzy observer, the plant's f for the
  /// common-gain form). Throws std::invalid_argument naming the field.
  Observer(TSModel model, GainsFile gains);

  /// F(x̂, u, y).
  Vec rhs(const Vec& xhat, const Vec& u, const Vec& y) const;

  ObserverForm form() const { return form_; }
  /// The premises are evaluated at x̂ + C⁺(y − Cx̂) (measured premises) instead of at x̂.
  bool premises_from_output() const { return C_pinv_.size() != 0; }
  /// C⁺ (n × p) when premises_from_output(), else empty.
  const Mat& output_pinv() const { return C_pinv_; }
  /// The gain of rule i (the common gain for every i in the common-gain form).
  const Mat& gain(int i) const;
  const TSModel& model() const { return model_; }
  const GainsFile& gains() const { return gains_; }

 private:
  TSModel model_;
  GainsFile gains_;
  ObserverForm form_ = ObserverForm::Fuzzy;
  Mat C_pinv_;
};

}  // namespace tsobs::verify
