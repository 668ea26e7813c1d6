// `tracetwin generate`: a family of scenarios from one, each the same cell and task with the
// work object placed elsewhere on the table (drawn within given offsets and turns), written as
// plain scenario files into a folder that `tracetwin sweep` can take whole (`scenarios: [DIR]`).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tracetwin/hal/registry.hpp"

namespace tracetwin::tools {

struct FamilySpec {
  std::string base;     ///< the scenario the family varies (its cell.work_pose is required)
  std::string out_dir;  ///< written into (created); an existing file of the same name is replaced
  int count = 20;       ///< scenarios drawn
  std::uint64_t seed = 1;  ///< of the draws (splitmix64: the same family everywhere)
  /// Uniform ranges of the offsets from the base's work pose: along the robot base's x and y
  /// (mm) and the turn about the table's normal (deg).
  std::array<double, 2> dx_mm{-100.0, 100.0};
  std::array<double, 2> dy_mm{-150.0, 150.0};
  std::array<double, 2> yaw_deg{-180.0, 180.0};
  /// When set, the workpiece resized too: its width, depth and height (a cylinder: its
  /// diameter and height) each scaled by a share drawn in this range (per cent of the base's),
  /// written as the family's own workpiece file beside each scenario. Box and cylinder
  /// workpieces only (a mesh has no sizes to scale).
  std::optional<std::array<double, 2>> size_pct;
};

struct GeneratedScenario {
  std::string file;
  std::string name;
  double x_mm = 0.0, y_mm = 0.0, yaw_deg = 0.0;  ///< the work pose drawn (absolute)
  std::array<double, 3> size_pct{100.0, 100.0, 100.0};  ///< the workpiece's scale per axis
};

/// Writes the family; every file is loaded back and validated like `tracetwin check`. Throws
/// hal::ConfigError (naming the base's field) or std::invalid_argument for a bad spec.
std::vector<GeneratedScenario> generate_family(const FamilySpec& spec,
                                               const hal::DeviceRegistry& registry);

}  // namespace tracetwin::tools
