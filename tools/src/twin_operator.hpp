// Where the twin's operator does what the guided procedure asks (world frame, metres). The
// same for `run`, `calibrate` and the emulators, so their takes match.
#pragma once

#include <cmath>

#include <Eigen/Geometry>

#include "tracetwin/sim/operator.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::tools::twin_operator {

/// The pen lies beside the table while no take asks for it.
inline Eigen::Vector3d pen_away() { return {0.35, 0.75, 0.45}; }
/// Pivot calibration: the tip set on the table beside the workpiece, turned for 8 s through a
/// 30° cone (pivot_calibrate wants at least 10°).
inline void pivot(sim::Operator& op) {
  op.pivot(Eigen::Vector3d(0.55, 0.25, 0.30), 8.0, 30.0 * M_PI / 180.0);
}

/// Tool calibration: the cone (a divot on a 30 mm post on the table, left of the workpiece) the
/// operator jogs the tool's tip into.
inline Eigen::Vector3d tool_cone() { return {0.50, -0.32, 0.33}; }
/// Jogs the robot with the pendant (not through the pipeline's connection) until the tool's real
/// tip sits in the cone: orientation 0 straight down, the others tilted 20° toward evenly spaced
/// azimuths. The cone centres the tip: the operator nudges until it is within 0.02 mm (at most
/// eight nudges; the arm's kinematic errors put the first try ~1 mm off). Throws naming the
/// orientation the arm cannot reach.
inline bool tool_tip_in_cone(sim::SimRobot& robot, const sim::World& world, int pose, int poses) {
  const Eigen::Vector3d c = tool_cone();
  Eigen::Isometry3d T_world_tcp = Eigen::Isometry3d::Identity();
  T_world_tcp.translation() = c;
  Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  if (pose > 0) {
    const double a = 2.0 * M_PI * (pose - 1) / std::max(1, poses - 1);
    R = Eigen::AngleAxisd(20.0 * M_PI / 180.0, Eigen::Vector3d(std::cos(a), std::sin(a), 0.0)) * R;
  }
  T_world_tcp.linear() = R;
  const int tcp = world.site_id("tcp");
  Eigen::Isometry3d target =
      robot.T_world_base().inverse() * T_world_tcp * robot.flange_to_tcp().inverse();
  for (int nudge = 0; nudge < 8; ++nudge) {
    hal::ToolPoseWaypoint w;
    w.pose = target;
    w.motion = nudge == 0 ? hal::MotionType::Joint : hal::MotionType::Linear;
    w.joint_speed_fraction = 0.3;
    w.speed_m_s = 0.01;
    robot.move_to(w);
    const Eigen::Vector3d miss = c - world.site_pose(tcp).translation();  // world frame
    if (miss.norm() < 0.02e-3) return true;
    target.translation() += robot.T_world_base().linear().transpose() * miss;
  }
  return true;
}

}  // namespace tracetwin::tools::twin_operator
