// `tracetwin run` (issue 9).
#pragma once

#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

/// Runs the scenario's pipeline and writes DIR/report.json, report.html, the programs (.JBI,
/// .csv) and the depth PNGs. Returns 0 when the run completes and meets `expect:`, 1 when it
/// completes but misses a bound, 2 when a stage failed (the report says which).
int run_scenario(const LoadedScenario& scenario, const std::string& out_dir, bool progress = true);

}  // namespace tracetwin::tools
