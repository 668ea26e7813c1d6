// Whether the robot reaches a twin scenario's task as its program would hold the tool: at each
// point of the task's true curve the TCP on it, the tool along the surface normal, its x along the
// path (or against it). Used by `tracetwin generate` to place work where a cell designer would:
// within the arm's reach for the task.
#pragma once

#include <cstddef>
#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

struct TaskReach {
  std::size_t points = 0;   ///< task points checked
  std::size_t reached = 0;  ///< with an IK solution whose joints keep the margin to their limits
  std::string first_miss;   ///< the first point missed and why, when any
  bool all() const { return points > 0 && reached == points; }
};

/// Checks the task every `spacing_m` of arc length with the controller's nominal kinematics,
/// each point's IK seeded from the previous one (as a program runs), each joint at least
/// `margin_rad` inside its limits.
TaskReach task_reach(const LoadedScenario& scenario, double spacing_m, double margin_rad);

/// Whether the twin's tool calibration (the tip jogged into the cell's calibration cone in each
/// of the scenario's tool orientations, tools/src/twin_operator.hpp) runs clear of the placed
/// work: empty when it does, else why not ("... the arm is blocked: scanner touches ...").
std::string tool_calibration_blocked(const LoadedScenario& scenario);

}  // namespace tracetwin::tools
