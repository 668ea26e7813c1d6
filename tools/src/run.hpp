// `tracetwin run` (issue 9).
#pragma once

#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

struct RunOptions {
  bool progress = true;  ///< stage progress on stderr
  DeviceWrappers wrap;   ///< decorators around the devices (recording, dumping)
};

/// Runs the scenario's pipeline and writes DIR/report.json, report.html, the programs (.JBI,
/// .csv) and the depth PNGs. In the twin the report holds the ground-truth figures; on real
/// devices only what the pipeline measures itself. Returns 0 when the run completes and meets
/// `expect:`, 1 when it completes but misses a bound, 2 when a stage failed (the report says
/// which).
int run_scenario(const LoadedScenario& scenario, const std::string& out_dir,
                 const RunOptions& options = {});

}  // namespace tracetwin::tools
