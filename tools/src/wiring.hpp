// tools/ is the only place that wires a config to concrete devices (DESIGN.md).
#pragma once

#include <string>
#include <vector>

#include "evaluate.hpp"
#include "tracetwin/core/params.hpp"
#include "tracetwin/core/pipeline.hpp"
#include "tracetwin/hal/registry.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/operator.hpp"

namespace tracetwin::tools {

/// Every driver this build knows.
hal::DeviceRegistry make_registry();

/// A scenario with every section read and validated by the layer that owns it.
struct LoadedScenario {
  hal::Scenario scenario;
  sim::CellConfig cell;
  sim::OperatorSettings operator_settings;
  core::PipelineParams pipeline;
  core::PipelineSetup setup;  ///< `calibration:`
  Expectations expect;        ///< `expect:`
};

/// Loads and validates the whole scenario; throws hal::ConfigError listing every problem.
LoadedScenario load_and_validate(const std::string& file, const std::vector<std::string>& overrides,
                                 const hal::DeviceRegistry& registry);

}  // namespace tracetwin::tools
