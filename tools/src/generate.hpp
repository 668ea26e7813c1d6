// `tracetwin generate`: a family of scenarios from one, each the same cell and task with the
// work object placed elsewhere on the table (drawn within given offsets and turns), written as
// plain scenario files into a folder that `tracetwin sweep` can take whole (`scenarios: [DIR]`).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "task_reach.hpp"
#include "tracetwin/hal/registry.hpp"

namespace tracetwin::tools {

/// One workpiece a family draws: its file, the tasks drawn from (uniformly), and optionally a
/// resize range (per cent of its size; box and cylinder workpieces only).
struct WorkpieceChoice {
  std::string file;
  std::vector<std::string> tasks;
  std::optional<std::array<double, 2>> size_pct;
};

struct FamilySpec {
  std::string name;     ///< the scenarios' names are NAME_pK (empty: the base's name)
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
  /// When not empty, each scenario's workpiece and task drawn from these (uniformly), each
  /// with its own size range instead of `size_pct`.
  std::vector<WorkpieceChoice> workpieces;
  /// When set, the demonstrating hand drawn too: operator.speed_mm_s, operator.lateral_rms_mm.
  std::optional<std::array<double, 2>> speed_mm_s, lateral_rms_mm;
  /// When set, a draw is kept only when the arm reaches every point of its task (the tool on
  /// the true curve along its normal, nominal kinematics) with each joint this far inside its
  /// limits, and the twin's tool calibration at the cell's cone runs clear of the work;
  /// otherwise drawn again: a cell designer places work within reach, clear of the fixtures.
  std::optional<double> reach_margin_deg;
  /// `scan_reach`: with reach_margin_deg, the draw must also let a scanner pose within that
  /// margin see the face beyond the task's edge wherever the task runs along one (a cell
  /// designer places work so the scanner can see what the method measures).
  bool scan_reach = false;
  int max_draws = 100;  ///< draws per scenario before the family is refused (`max_draws`)
};

/// A family file (`family: NAME` at its top): `base` (a scenario, relative to the file),
/// `count`, `seed`, `dx_mm`, `dy_mm`, `yaw_deg` ([LOW, HIGH]), `workpieces` (a list of
/// {file, tasks: [...], size_pct: [LOW, HIGH]}), `operator: {speed_mm_s, lateral_rms_mm}`,
/// `reach_margin_deg`, `scan_reach`, `max_draws`.
/// Throws hal::ConfigError naming the file and the field.
FamilySpec load_family_file(const std::string& path);

/// Whether `path` is a family file (a YAML map with a `family` key) rather than a scenario.
bool is_family_file(const std::string& path);

struct GeneratedScenario {
  std::string file;
  std::string name;
  double x_mm = 0.0, y_mm = 0.0, yaw_deg = 0.0;  ///< the work pose drawn (absolute)
  std::array<double, 3> size_pct{100.0, 100.0, 100.0};  ///< the workpiece's scale per axis
  std::string workpiece, task;  ///< as the scenario names them
  /// The placements thrown away before this one, and why (placement_problem).
  std::vector<PlacementProblem> rejected;
};

/// Writes the family; every file is loaded back and validated like `tracetwin check`. Throws
/// hal::ConfigError (naming the base's field) or std::invalid_argument for a bad spec.
std::vector<GeneratedScenario> generate_family(const FamilySpec& spec,
                                               const hal::DeviceRegistry& registry);

}  // namespace tracetwin::tools
