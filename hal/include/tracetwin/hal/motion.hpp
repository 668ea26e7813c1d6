// The controller's motion planning on its nominal model: Cartesian and joint moves turned
// into joint setpoints at the interpolation period. One planner for every robot driver, so
// the twin (sim::SimRobot) and the real controller's client (MotoROS streams joint points)
// move the tool the same way.
#pragma once

#include <string>
#include <vector>

#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

struct MotionSettings {
  double control_period_s = 0.004;                    ///< interpolation period
  double linear_accel_m_s2 = 0.5;                     ///< MOVL ramp
  double rotation_speed_rad_s = 60.0 * M_PI / 180.0;  ///< tool rotation speed in a MOVL
};

/// Setpoints every control_period_s from q0 (the first element) through the waypoints: MOVL
/// on the straight line with a trapezoidal speed profile (slerp for the orientation), MOVJ
/// with a cosine profile at the waypoint's fraction of each joint's top speed. Throws
/// std::runtime_error "robot: waypoint K (flange at X Y Z mm): why" when a target or a point
/// on a line is unreachable or a joint would exceed its speed.
std::vector<Eigen::VectorXd> plan_tool_motion(const SerialChain& chain, const IkOptions& ik,
                                              const Eigen::VectorXd& q0,
                                              const ToolPoseTrajectory& trajectory,
                                              const MotionSettings& settings);

/// Empty when the step dq over dt keeps every joint within its top speed; else which joint
/// and how fast.
std::string joint_speed_error(const SerialChain& chain, const Eigen::VectorXd& dq, double dt);

}  // namespace tracetwin::hal
