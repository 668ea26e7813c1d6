// Absolute accuracy of the simulated robot over the reachable part of the table: the TCP the
// controller believes (nominal kinematics) against where it really is (the MuJoCo arm with
// its errors), for the same joint positions. Used by `tracetwin probe robot` and the tests.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/sim/sim_robot.hpp"

namespace tracetwin::sim {

struct SurveyPose {
  Eigen::Vector3d tcp_world;  ///< the commanded TCP position, world frame
  bool reachable = false;
  Eigen::VectorXd q;
  double error_m = 0.0;  ///< |actual TCP − nominal TCP|
  Eigen::Vector3d actual_tcp = Eigen::Vector3d::Zero(), nominal_tcp = Eigen::Vector3d::Zero();
};

struct RobotSurvey {
  std::vector<SurveyPose> poses;
  int nx = 0, ny = 0, nz = 0;  ///< grid size (x fastest)
  double spacing_m = 0.0;
  double ik_success_fraction = 0.0;
  double max_error_m = 0.0, mean_error_m = 0.0;
  /// What is left after the best rigid fit of nominal onto actual TCP positions over the grid:
  /// the error a robot–tracker (base) calibration over this volume cannot take out (§3.4).
  double max_error_after_base_fit_m = 0.0, mean_error_after_base_fit_m = 0.0;
  /// Largest error difference between reachable grid neighbours.
  double max_neighbour_difference_m = 0.0;
};

/// A grid with `spacing_m` over x in [x0, x1], y in [y0, y1], z in [z0, z1] (world), tool
/// pointing straight down; IK seeded from the previous grid point (as a program would be).
RobotSurvey survey_robot(const SimRobot& robot, const Eigen::Vector3d& lo,
                         const Eigen::Vector3d& hi, double spacing_m);

/// The flange target that puts the TCP at `tcp_world` with the tool pointing down (world −z).
Eigen::Isometry3d tool_down_flange_target(const SimRobot& robot, const Eigen::Vector3d& tcp_world,
                                          double yaw_rad = 0.0);

/// The flange target that puts the camera `camera` (hal frame) at `camera_world` looking
/// straight down, image x along world x.
Eigen::Isometry3d camera_down_flange_target(const SimRobot& robot, const World& world,
                                            const std::string& camera,
                                            const Eigen::Vector3d& camera_world);

}  // namespace tracetwin::sim
