// Whether a drawn twin cell is one a designer would lay out: the robot reaches its task as its
// program would hold the tool (at each point of the task's true curve the TCP on it, the tool
// along the surface normal, its x along the path or against it), and the work leaves the cell's
// calibration moves clear. Used by `tracetwin generate`.
#pragma once

#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

/// Why the drawn cell is not one a designer would lay out, or empty when it is: the arm must
/// reach the task every `spacing_m` of arc length with the controller's nominal kinematics,
/// each point's IK seeded from the previous one (as a program runs), each joint at least
/// `margin_rad` inside its limits; and the twin's tool calibration (the tip jogged into the
/// cell's calibration cone in each of the scenario's tool orientations,
/// tools/src/twin_operator.hpp) must run clear of the placed work. One twin world for both.
std::string placement_problem(const LoadedScenario& scenario, double spacing_m, double margin_rad);

}  // namespace tracetwin::tools
