// The simulated devices' registration and the sim-only scenario sections.
#pragma once

#include <string>

#include "tracetwin/hal/registry.hpp"

namespace tracetwin::sim {

/// The `cell:` section: which MJCF cell. (The workpiece choice arrives with the cell issue.)
struct CellConfig {
  std::string model;  ///< resolved path of the cell MJCF
};
/// Reads and validates `cell:` (the model file must exist); problems go to its diagnostics.
CellConfig load_cell(hal::ConfigSection cell);

/// Registers the "sim" tracker, camera and robot drivers.
void register_devices(hal::DeviceRegistry& registry);

}  // namespace tracetwin::sim
