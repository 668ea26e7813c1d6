// Whether a drawn twin cell is one a designer would lay out: the robot reaches its task as its
// program would hold the tool (at each point of the task's true curve the TCP on it, the tool
// along the surface normal, its x along the path or against it), and the work leaves the cell's
// calibration moves clear, and (optionally) a scanner pose it can hold sees the face beyond the
// task's edge. Used by `tracetwin generate`.
#pragma once

#include <string>

namespace tracetwin::tools {

struct LoadedScenario;

/// Why a drawn cell is not one a designer would lay out (placement_problem).
struct PlacementProblem {
  enum class Kind {
    none,             ///< it is one
    task_reach,       ///< the arm does not reach a point of the task with the margin
    tool_calibration, ///< the work blocks the tool calibration's moves
    scan_view,        ///< no scanner pose the arm holds sees the face beyond the task's edge
  };
  Kind kind = Kind::none;
  std::string why;  ///< where and what, in words; empty for Kind::none
  explicit operator bool() const { return kind != Kind::none; }
};

/// Why the drawn cell is not one a designer would lay out, or Kind::none when it is: the arm
/// must reach the task every `spacing_m` of arc length with the controller's nominal
/// kinematics, each point's IK seeded from the previous one (as a program runs), each joint at
/// least `margin_rad` inside its limits; and the twin's tool calibration (the tip jogged into
/// the cell's calibration cone in each of the scenario's tool orientations,
/// tools/src/twin_operator.hpp) must run clear of the placed work. With `scan_views`, also
/// wherever the task runs along an edge, the face beyond it must be seen by some scanner pose
/// the arm holds with that margin (see scan_view_miss). One twin world for all.
PlacementProblem placement_problem(const LoadedScenario& scenario, double spacing_m,
                                   double margin_rad, bool scan_views = false);

}  // namespace tracetwin::tools
