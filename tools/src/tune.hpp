// `tracetwin tune SPEC.yaml`: a derivative-free optimiser (NLopt) over a spec's `tune:`
// parameters, each evaluation a sweep of the spec's runs with one parameter set, stored in the
// sweep's SQLite like any sweep (a re-run reuses the rows it already has).
#pragma once

#include <ostream>

#include "sweep.hpp"

namespace tracetwin::tools {

/// Evaluates the defaults first (the objective to beat, and the start: the defaults' values as
/// the runs report them, or the middle of a range they lie outside), then up to
/// max_evaluations parameter sets chosen by the algorithm, minimising the spec's objective
/// (TuneSpec). Prints each evaluation, the best set, its improvement over the defaults and,
/// with check_seeds / check_replays, both on runs it did not see; writes the best set as a YAML
/// overlay (OUT/best.yaml, for `tracetwin run --overlay` or a scenario's `include:`). Returns 0,
/// 130 when interrupted; throws on a bad spec.
int run_tune(SweepSpec spec, SweepOptions options, std::ostream& out);

}  // namespace tracetwin::tools
