#pragma once
// The discrete observer as plain C99 (tsobs export-c, docs/design.md §12): NAME.h and NAME.c with
//   #define NAME_NX / NAME_NU / NAME_NY / NAME_SAMPLE_TIME
//   typedef struct { double xhat[NAME_NX]; } NAME_state;
//   void NAME_init(NAME_state *s, const double xhat0[NAME_NX]);
//   void NAME_step(NAME_state *s, const double u[NAME_NU], const double y[NAME_NY]);
// No heap, no global mutable state (the model data are static const), nothing beyond <math.h>.
// NAME_step performs the operations of verify::DiscreteObserver::step in the same order, with the
// model's numbers as exact literals: compiled without floating-point contraction (ISO C modes,
// -ffp-contract=off) it gives the same bits as `tsobs estimate`.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/certify.hpp"
#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/verify/sample_period.hpp"

#include <string>

namespace tsobs::codegen {

/// A C identifier: [A-Za-z_][A-Za-z0-9_]*, not a C99 keyword, not reserved (no leading "__" or
/// "_" + capital).
bool is_c_identifier(const std::string& s);
/// The model's name made a C identifier (other characters become '_'; "observer" when nothing is
/// left; a leading digit gets "m_").
std::string c_identifier_from(const std::string& name);

struct CObserverSettings {
  std::string name;  ///< the prefix of everything the code defines; a C identifier
  double sample_time = 0.0;
  verify::DiscreteMethod method = verify::DiscreteMethod::Euler;
  bool single = false;  ///< float instead of double
  /// Throws std::invalid_argument naming the flag (--name, --sample-time).
  void validate() const;
};

/// What the header's opening comment states: the continuous certificate, the certificate at the
/// sample period, and the largest certified period of the method.
struct CObserverProof {
  verify::Certificate continuous;
  verify::SamplePeriodCertificate sample_period;
  verify::MaxSampleTime max_sample_time;
};

struct CObserver {
  std::string header;  ///< NAME.h
  std::string source;  ///< NAME.c
};

/// Generates the two files. Throws std::invalid_argument when the model's plant cannot write its
/// premises (or its f, for dmvt) as C, or the numbers do not fit the chosen type.
CObserver generate_c_observer(const TSModel& model, const GainsFile& gains, const CObserverProof& proof,
                              const CObserverSettings& settings);

}  // namespace tsobs::codegen
