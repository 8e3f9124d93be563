#pragma once
// Numbers a model file gives that its own data can contradict (docs/design.md §11). Each check
// looks for a witness — a point of the domain where the model's plant disagrees with the given
// number — and refuses the file with it (a ModelFileError naming the field). A number no witness
// contradicts stays the user's (Provenance::Given): the guarantee names it as an assumption.
//
//   premise ranges   a linear premise c·x reaches its extremes at corners of the domain box:
//                    the given [min, max] must cover them (else the memberships clip inside the
//                    domain and the T-S model is not the plant there);
//   Jacobian vertices the plant's Jacobian at sampled points (the box's corners, its centre and
//                    seeded random points) must lie in the element-wise box of the given
//                    vertices (a necessary condition for their convex hull to contain it).
// The β numbers need the global search of synth/ and are checked by the design pipeline.

#include "tsobs/model/ts_model.hpp"

namespace tsobs {

/// Throws ModelFileError (with the witness) when a given premise range or Jacobian vertex set is
/// contradicted by the model's own plant on its domain; does nothing where there is nothing to
/// check (no domain, no plant, nothing given).
void check_given_numbers(const TSModel& model);

/// Sampled points of the domain used by the checks: its corners (when n <= 10), its centre and
/// `random` seeded uniform points.
std::vector<Vec> domain_samples(const Box& domain, int random, unsigned long long seed = 1);

}  // namespace tsobs
