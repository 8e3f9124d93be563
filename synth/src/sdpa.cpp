// SDPA sparse export (sdpa.hpp).

#include "tsobs/synth/sdpa.hpp"

#include "tsobs/model/format.hpp"
#include "tsobs/model/gains_file.hpp"  // write_text_file_atomic

#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace tsobs::synth {

std::string sdpa_text(const Problem& problem, const std::string& comment) {
  problem.validate();
  if (problem.has_bilinear())
    throw std::invalid_argument(
        "max-alpha has a bilinear term; export with a fixed --alpha: --objective feasible --alpha A writes the margin "
        "problem at alpha = A (minimise t; a design with decay rate A exists when t* <= 0)");
  const int m = problem.num_vars();
  if (m == 0) throw std::invalid_argument("the problem has no variables; SDPA needs at least one");
  const int nb = static_cast<int>(problem.blocks.size());

  // (matrix, block, i, j) -> value, upper triangle (i <= j), 1-based; duplicates summed.
  std::map<std::tuple<int, int, int, int>, double> entries;
  for (int k = 0; k < nb; ++k) {
    const Block& b = problem.blocks[k];
    for (const Coef& c : b.coefs) {
      const int mat = c.var < 0 ? 0 : c.var + 1;
      // F_0 = F_k0 + εI, F_j = −F_kj; our (row >= col) is SDPA's (col <= row).
      entries[{mat, k + 1, c.col + 1, c.row + 1}] += c.var < 0 ? c.value : -c.value;
    }
    if (problem.epsilon != 0.0)
      for (int i = 0; i < b.size; ++i) entries[{0, k + 1, i + 1, i + 1}] += problem.epsilon;
  }
  int nbound = 0;
  for (int j = 0; j < m; ++j) {
    const Variable& v = problem.vars[j];
    if (std::isfinite(v.lower)) {  // x_j − l_j >= 0
      ++nbound;
      entries[{j + 1, nb + 1, nbound, nbound}] += 1.0;
      entries[{0, nb + 1, nbound, nbound}] += v.lower;
    }
    if (std::isfinite(v.upper)) {  // u_j − x_j >= 0
      ++nbound;
      entries[{j + 1, nb + 1, nbound, nbound}] += -1.0;
      entries[{0, nb + 1, nbound, nbound}] += -v.upper;
    }
  }

  std::string cm = comment;
  for (char& ch : cm)
    if (ch == '"' || ch == '\n') ch = ' ';
  std::ostringstream os;
  os << '"' << cm << "\"\n" << m << "\n" << (nb + (nbound > 0 ? 1 : 0)) << "\n";
  for (int k = 0; k < nb; ++k) os << problem.blocks[k].size << (k + 1 < nb || nbound > 0 ? " " : "");
  if (nbound > 0) os << -nbound;
  os << "\n";
  for (int j = 0; j < m; ++j) os << fmt(problem.c(j), kRoundTripDigits) << (j + 1 < m ? " " : "");
  os << "\n";
  for (const auto& [key, value] : entries) {
    if (value == 0.0) continue;
    const auto& [mat, blk, i, j] = key;
    os << mat << " " << blk << " " << i << " " << j << " " << fmt(value, kRoundTripDigits) << "\n";
  }
  return os.str();
}

void export_sdpa(const Problem& problem, const std::string& path, const std::string& comment) {
  write_text_file_atomic(path, sdpa_text(problem, comment));
}

}  // namespace tsobs::synth
