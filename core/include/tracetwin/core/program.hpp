// Program generation through hal::Robot's nominal model (IK per target, joint-speed checks),
// and its export as a Yaskawa INFORM job and CSV.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::core {

/// Program generation (`pipeline.program`).
struct ProgramParams {
  double speed_m_s = 0.02;            ///< `speed_mm_s`: TCP speed of the linear moves
  double approach_m = 0.05;           ///< `approach_mm`: approach/retreat along −tool z (0: none)
  double joint_speed_fraction = 0.1;  ///< `joint_speed_fraction`: the approach MOVJ
  /// `joint_speed_margin`: a linear move whose joints would need more than this share of
  /// their top speed at speed_mm_s (near a wrist singularity) is given a lower speed.
  double joint_speed_margin = 0.8;
};

struct ProgramPoint {
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();  ///< T_base_flange
  Eigen::VectorXd q;                                         ///< joint target, rad
  hal::MotionType motion = hal::MotionType::Linear;
  double speed_m_s = 0.0;
  double joint_speed_fraction = 0.0;
};

struct RobotProgram {
  std::string name = "TRACETWIN";
  std::vector<std::string> joint_names;
  std::vector<ProgramPoint> points;
  std::size_t slowed_points = 0;  ///< linear moves given less than speed_mm_s (joint speed)
  double min_speed_m_s = 0.0;     ///< the lowest linear speed in the program
  hal::ToolPoseTrajectory trajectory() const;
};

/// IK for every flange target (each seeded by the previous solution), with approach and
/// retreat. A linear move's speed is lowered where its joint change over its length would
/// need more than joint_speed_margin of a joint's top speed (the controller would refuse it). Every
/// unreachable target is reported, by index, with the reason; then StageError("program") is thrown
/// listing them all, before anything moves.
RobotProgram make_program(const std::vector<Eigen::Isometry3d>& flange_targets,
                          const hal::Robot& robot, const ProgramParams& params);

/// Paces `program` like `reference` (a program over the same targets, offset or corrected):
/// each linear move goes no faster than the reference's same move. A servo's path error grows
/// with speed (lag, and where the joints move fast, off the path), so a correction measured on
/// the reference's run holds on this one only at the reference's pace. Returns the moves slowed;
/// `faster` gets the moves where this program is already the slower one (its own joint limit).
/// Programs of different lengths are left as they are (returns 0).
int pace_like(RobotProgram& program, const RobotProgram& reference, int* faster = nullptr);

/// The largest turn of the tool between two consecutive target frames, and the first of the
/// two (0 and 0 for fewer than two frames).
struct TargetTurn {
  double angle_rad = 0.0;
  std::size_t at = 0;
};
TargetTurn largest_target_turn(const std::vector<Eigen::Isometry3d>& targets);

/// A Yaskawa INFORM job (.JBI) with Cartesian positions in the robot frame (mm, deg; Rx Ry Rz
/// fixed angles about x, y, z) and MOVJ/MOVL instructions. `date` as YYYY/MM/DD HH:MM.
std::string to_jbi(const RobotProgram& program, const std::string& date);
/// CSV: index, motion, speed, flange x y z (mm) qw qx qy qz, joints (rad).
std::string to_csv(const RobotProgram& program);

}  // namespace tracetwin::core
