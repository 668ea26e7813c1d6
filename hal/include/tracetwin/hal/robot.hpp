// The robot interface (Motoman controller over MotoROS, or sim::SimRobot).
// Poses are what the *controller* believes, from its nominal kinematics.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

/// Result of an inverse-kinematics request on the robot's nominal model.
struct IkResult {
  bool ok = false;
  Eigen::VectorXd position_rad;  ///< joint solution when ok
  std::string error;             ///< why not, when !ok: "joint B beyond limit", "singular", ...
};

class Robot {
 public:
  virtual ~Robot() = default;

  virtual void connect() = 0;
  virtual void disconnect() = 0;
  virtual void set_servo(bool on) = 0;
  virtual bool servo_on() const = 0;

  /// Joint names in controller order.
  virtual std::vector<std::string> joint_names() const = 0;
  /// Lower and upper joint limits, rad, in controller order.
  virtual Eigen::VectorXd lower_limits_rad() const = 0;
  virtual Eigen::VectorXd upper_limits_rad() const = 0;
  /// Top joint speeds, rad/s, in controller order (what the controller's MOVL refuses beyond).
  virtual Eigen::VectorXd max_speed_rad_s() const = 0;

  virtual JointState joint_state() = 0;
  /// T_base_flange as the controller believes it (nominal forward kinematics).
  virtual Eigen::Isometry3d flange_pose() = 0;

  /// Nominal forward kinematics: T_base_flange for joint positions q.
  virtual Eigen::Isometry3d forward_kinematics(const Eigen::VectorXd& q) const = 0;
  /// Nominal inverse kinematics for T_base_flange, starting from `seed` (current joints if empty).
  virtual IkResult inverse_kinematics(const Eigen::Isometry3d& T_base_flange,
                                      const std::optional<Eigen::VectorXd>& seed) const = 0;

  /// Starts a motion and returns at once; time advances only while some device call waits
  /// (wait_motion_done, a tracker frame, a capture). Throws if the servos are off or a target
  /// cannot be reached, naming the target index and why.
  virtual void start(const ToolPoseTrajectory& trajectory) = 0;
  virtual void start(const JointTrajectory& trajectory) = 0;
  virtual bool motion_done() = 0;
  /// Blocks until the current motion has finished.
  virtual void wait_motion_done() = 0;

  /// Convenience: start + wait for one Cartesian target.
  void move_to(const ToolPoseWaypoint& target) {
    start(ToolPoseTrajectory{target});
    wait_motion_done();
  }
};

}  // namespace tracetwin::hal
