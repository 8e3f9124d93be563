#pragma once
// The max-alpha rows of the benchmark (docs/design.md §8, "max-alpha"): `tsobs_bench max-alpha`.
//
// Rows: the FJRM (premise sets z2 and paper16) × {nominal, dmvt} × {encoder y = (x1, x4), twist
// y = x4}, and the synthetic family (nominal) at r = 16, 64, 256, 1024. For each row:
//   tsobs    `barrier`: the design pipeline's α search (synth/max_alpha.hpp) in a child process,
//            model in -> verified gains out, with its certified interval [α_lo, α_hi];
//            `cli`: `tsobs design --objective max-alpha` as a process; `barrier-bisect`: tsobs's
//            barrier on the references' bisection (what the search's Newton steps save).
//   reference SDPA, DSDP, CSDP by bisection on α over the exported fixed-α margin problem
//            (measure.cpp: alpha_step, run_alpha_bisection), to the same relative α tolerance.
// A row counts when tsobs's certified interval is at most 1e-5 wide (relative); the speed-up is
// against the fastest reference that ended with an α (a feasible step); each reference's α is
// reported with its distance from tsobs's interval. Writes <out>/<name>.md, .csv, -steps.csv and
// -rows.json (--resume), and never touches the lipschitz grid's files.

namespace tsobs::bench {

/// Entry point of `tsobs_bench max-alpha [options]` (argv[0] is "max-alpha").
int alpha_main(int argc, char** argv);

}  // namespace tsobs::bench
