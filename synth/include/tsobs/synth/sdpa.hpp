#pragma once
// Export of an LMI problem (lmi.hpp) in SDPA sparse format (.dat-s), so that SDPA, CSDP or DSDP
// can solve it (docs/design.md §4 "export"; the runner the tests and the benchmark use is in
// synth/reference/, not part of the public API).
//
// SDPA's primal form is   minimise cᵀx  s.t.  Σ_j F_j x_j − F_0 ⪰ 0.
// Our block k, M_k(x) = F_k0 + Σ_j x_j F_kj ⪯ −ε I, is  Σ_j x_j (−F_kj) − (F_k0 + ε I) ⪰ 0, so
//   F_j(block k) = −F_kj,   F_0(block k) = F_k0 + ε I.
// Finite variable bounds become one diagonal block: x_j − l_j >= 0 (F_j = 1, F_0 = l_j) and
// u_j − x_j >= 0 (F_j = −1, F_0 = −u_j).

#include "tsobs/synth/lmi.hpp"

#include <string>

namespace tsobs::synth {

/// The .dat-s text of a problem. Throws std::invalid_argument when the problem has a bilinear
/// term ("max-alpha has a bilinear term; export with a fixed --alpha") or no variables, or
/// fails Problem::validate().
std::string sdpa_text(const Problem& problem, const std::string& comment = "tsobs export");
/// Writes sdpa_text() atomically (temp file + rename): an existing file is replaced whole or
/// not at all. Throws std::runtime_error when the file cannot be written.
void export_sdpa(const Problem& problem, const std::string& path, const std::string& comment = "tsobs export");

}  // namespace tsobs::synth
