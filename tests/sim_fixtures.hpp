// Shared set-ups for the simulator tests.
#pragma once

#include "tracetwin/sim/sim_robot.hpp"

namespace tracetwin::testing {

/// The simulated robot with no kinematic errors and no vibration: its actual arm equals the
/// controller's nominal model.
inline sim::SimRobotSettings exact_robot() {
  sim::SimRobotSettings s;
  s.link_sigma_m = 0.0;
  s.joint_zero_sigma_rad = 0.0;
  s.vibration_rad = 0.0;
  return s;
}

}  // namespace tracetwin::testing
