// tools/ is the only place that wires a config to concrete devices (DESIGN.md).
#pragma once

#include <functional>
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
/// The demonstration is a person's at a real tracker (`devices.tracker.driver: mixed`): the
/// twin's operator stays out of it, and the take ends when the real tracker's take does.
bool person_demonstrates(const hal::Scenario& scenario);

/// A scenario with every section read and validated by the layer that owns it.
struct LoadedScenario {
  hal::Scenario scenario;
  sim::CellConfig cell;
  sim::OperatorSettings operator_settings;
  core::PipelineParams pipeline;
  core::PipelineSetup setup;  ///< `calibration:`
  Expectations expect;        ///< `expect:`
  /// Some device is simulated: the cell (`cell:`) is the twin's and ground truth exists. Else
  /// a real cell (or the real drivers against emulators): no `cell:` needed, no truth.
  bool twin = true;
  std::vector<std::string> overrides;  ///< the command line's --set / --seed, as given
};

/// The scenario's tracker, camera and robot, created through the registry and sharing one twin
/// world (made here from the cell, so the caller can reach it for the operator and the truth).
struct Devices {
  hal::SharedResources shared;
  std::shared_ptr<sim::World> world;
  std::unique_ptr<hal::Robot> robot;
  std::unique_ptr<hal::Tracker> tracker;
  std::unique_ptr<hal::DepthCamera> camera;
  /// The tracker as made, inside any wrapper (owned by `tracker`).
  const hal::Tracker* made_tracker = nullptr;
};
/// Optional decorators applied to each device as it is made (each gets the device and returns
/// the one the pipeline sees).
struct DeviceWrappers {
  std::function<std::unique_ptr<hal::Tracker>(std::unique_ptr<hal::Tracker>)> tracker;
  std::function<std::unique_ptr<hal::DepthCamera>(std::unique_ptr<hal::DepthCamera>)> camera;
  std::function<std::unique_ptr<hal::Robot>(std::unique_ptr<hal::Robot>)> robot;
};
/// `world` is made only for the twin (LoadedScenario::twin); null on real devices.
std::unique_ptr<Devices> make_devices(const LoadedScenario& scenario,
                                      const DeviceWrappers& wrap = {});

/// Loads and validates the whole scenario; throws hal::ConfigError listing every problem.
LoadedScenario load_and_validate(const std::string& file, const std::vector<std::string>& overrides,
                                 const hal::DeviceRegistry& registry);

}  // namespace tracetwin::tools
