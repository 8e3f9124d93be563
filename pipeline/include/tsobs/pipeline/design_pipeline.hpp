#pragma once
// The design pipeline (docs/design.md §9): model → detectability → β bound → solve → certify →
// gains file, with one Settings and one Result. The command line's `design` and the benchmark
// call it; it sits above synth (which solves) and verify (which decides), and neither of them
// knows about it.
//
//   1. Detectability of the matrices the condition uses (the rules, or the Jacobian vertices):
//      a dual certificate that verify re-checks ends the run as "infeasible" before any solve.
//   2. The β the domain requires (Eq 35, docs/design.md §5), for conditions with a β.
//   3. The solve (synth::solve_design), in optionally balanced state coordinates.
//   4. The verdict: verify::certify of the gains in the original coordinates. A backend's
//      success is only a claim; a run the backend did not finish (time or iteration limit,
//      divergence, numerical trouble) is never a design, even when its point would verify.
// The pipeline writes nothing: the verified gains file is in the Result for the caller to write.

#include "tsobs/model/certificate_file.hpp"
#include "tsobs/model/detectability.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/scaling.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/beta_bound.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/max_alpha.hpp"
#include "tsobs/verify/certify.hpp"
#include "tsobs/verify/lmi_certificate.hpp"

#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace tsobs::pipeline {

struct Settings {
  /// Condition, objective, α, β, the bounds κ_P / κ_W, ε, the normalisation and the reduced
  /// formulation (synth/conditions.hpp).
  synth::DesignSettings design;
  /// "auto" or a backend name (synth::backend_names()). auto: the barrier for affine problems
  /// (the fast path, docs/design.md §4), ipopt for max-alpha, whose α·P the barrier cannot take.
  std::string backend = "auto";
  /// Tolerance, iteration limit and per-backend options. time_limit_s [s] bounds the whole run:
  /// the β search gets what is left of it (at most beta.time_limit_s), the solve the rest.
  synth::SolverSettings solver;
  /// Balance the states by an exact power-of-2 diagonal scaling before solving (scaling.hpp);
  /// refused (std::invalid_argument) for a condition where that is not exact.
  bool scale_states = false;
  /// Compute the β the domain requires for conditions with a β (needs the model's domain). Off:
  /// only the model's own certified bound is recorded (the benchmark measures the solve path).
  bool compute_beta_required = true;
  /// The global search of the β bound (evaluations, seed, algorithm).
  synth::BetaBoundSettings beta;
  /// Spend the β search's whole budget even where the guarantee is decided after its scouting
  /// round (synth::BetaBoundSettings::tolerable_beta, which the pipeline sets from the solve's
  /// β* when this is false). The default ends it there: the rest would only tighten the printed
  /// lower estimate. Off or on, the same verdict.
  bool full_beta_search = false;
  /// verify's settings (random convex combinations, margin factor).
  verify::CertifySettings certify;
  /// A design is called optimal when its certified interval (Result::interval) is at most this
  /// wide, relative to the objective: 1e-5, the agreement the benchmark asks of a row to count
  /// (docs/design.md §8); the barrier's own tolerance (1e-8) leaves room below it.
  double optimal_width = 1e-5;
  /// Throws std::invalid_argument naming the field (the nested settings' validate() included).
  void validate() const;
};

/// How far the run got.
enum class Outcome {
  NotRun,         ///< "run_design was not called."
  NotDetectable,  ///< a re-checked detectability certificate: no common-P observer exists; no solve
  NoDesign,       ///< the backend returned no usable point
  Stopped,        ///< the backend did not finish: its point was checked, but it is not a design
  Decided,        ///< the backend finished and verify decided the verdict
};
const char* to_string(Outcome o);

/// The certified interval of the optimum of the run's objective, in its own units.
struct ObjectiveInterval {
  std::string units;  ///< "beta" (max-beta), "alpha" (max-alpha), "margin" (feasible: −max λ_max)
  double lower = std::numeric_limits<double>::quiet_NaN();  ///< certified: the verified design's value
  double upper = std::numeric_limits<double>::quiet_NaN();  ///< certified: the dual bound (+inf: unbounded)
  double relative_width = std::numeric_limits<double>::quiet_NaN();  ///< (upper − lower)/|upper|
  std::string upper_by;  ///< what proves the upper bound
  std::string covers;    ///< the design set the bound holds on
  /// The upper end holds only on designs within a common bound K that the run itself did not
  /// impose (bounds lifted: no bound on every design could be proved); `covers` names that set.
  /// The optimality word is then "optimal within bounds" at most.
  bool bounded_subset = false;
};

struct Timings {
  double detectability_s = 0.0;
  double beta_s = 0.0;
  double gains_s = 0.0;    ///< the gains file of the run (the solve's own stages are in Result::run)
  double certify_s = 0.0;  ///< verify::certify
  double total_s = 0.0;
};

struct Result {
  Outcome outcome = Outcome::NotRun;
  std::string message = "run_design was not called.";
  std::string backend;  ///< the backend that ran (auto resolved)

  /// Exact state scaling used (Settings::scale_states, not the identity); the design is solved
  /// in its coordinates, mapped back and certified in the original ones.
  std::optional<StateScaling> scaling;

  DetectabilityReport detectability;
  /// The re-check of the detectability certificate, when the analysis proposed one.
  std::optional<verify::CertificateCheck> detectability_check;

  /// The β search (Settings::compute_beta_required, conditions with β). beta_required and
  /// beta_required_lower are in the condition's units (structured: ‖φ‖/‖Ee‖; lipschitz ‖Δ‖/‖e‖),
  /// NaN when unknown.
  std::optional<synth::BetaBound> beta_bound;
  double beta_required = std::numeric_limits<double>::quiet_NaN();
  double beta_required_lower = std::numeric_limits<double>::quiet_NaN();
  /// Why no global search ran for a condition with a β (no domain, no premises, ...), or empty.
  std::string beta_note;

  synth::DesignRun run;  ///< the solve (status "not run" when the run ended before it)
  /// max-alpha on a backend that solves affine problems (the barrier): the α search, whose
  /// design run is `run` (the margin problem at α_lo) and whose refuted run bounds α from above.
  std::optional<synth::AlphaSearch> alpha_search;
  /// The backend finished (Optimal or Feasible): only then is a verified point a design.
  bool finished = false;

  /// The design in the original coordinates, its verdict and margin set; present when the
  /// backend returned a usable point (also for a stopped run, whose verdict is inconclusive).
  std::optional<GainsFile> gains;
  /// verify's certificate of `gains` (original coordinates); of the scaled design as well when
  /// the states were scaled (information: it is exactly congruent to the original).
  verify::Certificate certificate;
  std::optional<verify::Certificate> scaled_certificate;

  /// The run's verdict: verify's for a finished run, "inconclusive" for a stopped one,
  /// "infeasible" for a re-checked detectability certificate.
  verify::Verdict verdict = verify::Verdict::Inconclusive;
  /// The point verify checked proved (for a stopped run: "it would verify").
  bool point_verified = false;
  /// Verified, and the proof covers the observer on the domain with no assumption
  /// (certificate.guarantee says why; certificate.assumptions lists what it rests on otherwise).
  bool observer_proved = false;
  /// Bounds at their limit and caps of the formulation itself (α ≤ α_max, β* ≤ 1/√ε): an
  /// optimum at one of them is the formulation's limit, not the plant's supremum.
  std::vector<std::string> limits;

  /// The dual certificate the run gave, as verify re-checked it (the proof of an infeasible
  /// verdict, or the upper bound of the interval); `tsobs design --certificate FILE` writes it.
  std::optional<LmiCertificate> dual_certificate;
  /// What an infeasibility certificate proves; verdict Infeasible when it is proved.
  std::optional<verify::InfeasibilityProof> infeasibility;
  /// The certified interval of the optimum (verified designs whose run has a dual point).
  std::optional<ObjectiveInterval> interval;
  /// "optimal" (interval width <= Settings::optimal_width), "optimal within bounds" (as narrow, the
  /// upper end on a bounded subset only: ObjectiveInterval::bounded_subset), "not optimal" (the backend stopped
  /// short, or the interval is wider), "contradicted" (the backend reported optimal and the
  /// interval is wider than 1e-3: far beyond any backend's tolerance), "unknown" (no interval),
  /// "unbounded" (a homogeneous problem: every margin is reached by scaling).
  std::string optimality = "unknown";

  Timings timings;

  bool verified() const { return verdict == verify::Verdict::Verified; }
};

/// Runs the pipeline. Throws std::invalid_argument for bad settings, a model that lacks what the
/// condition needs (structured without H/E, dmvt without Jacobian vertices) or an unknown backend
/// — before any solve — and for a number of the model file the β search contradicts
/// (beta_required, mismatch.beta: the message has the witness) or an H that Δ is not in; solver
/// trouble is an outcome. A model without a domain or premises still runs: the guarantee says
/// what is not known.
Result run_design(const TSModel& model, const Settings& settings);

/// The backend "auto" stands for under these design settings.
std::string resolve_backend(const std::string& backend, const synth::DesignSettings& design);

/// Whether the formulation "auto" is the reduced one (docs/design.md §4): where the gains can be
/// eliminated — per-rule gains (not dmvt), bound_w none, objective not max-alpha — and the backend
/// (resolved) is the barrier, on which it was measured faster (benchmarks/results/reduced-notes.md:
/// its Newton system does not grow with r and the free W_i directions of the full problem are
/// gone). Everywhere else "auto" is the full formulation.
bool auto_reduced(const synth::DesignSettings& design, const std::string& backend);

/// The gains file of a run and verify's certificate of it: the verdict step on its own, for a
/// run made elsewhere (the benchmark's reference solvers). A point that is not a usable design
/// (verify refuses it, e.g. β* = 0) is "inconclusive" with the reason in the message.
struct Certified {
  GainsFile gains;
  verify::Certificate certificate;
};
Certified certify_run(const TSModel& model, const synth::DesignSettings& design, const synth::DesignRun& run,
                      const verify::CertifySettings& settings = {});

}  // namespace tsobs::pipeline
