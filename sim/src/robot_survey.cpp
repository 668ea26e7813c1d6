#include "tracetwin/sim/robot_survey.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace tracetwin::sim {

Eigen::Isometry3d tool_down_flange_target(const SimRobot& robot, const Eigen::Vector3d& tcp_world,
                                          double yaw_rad) {
  Eigen::Isometry3d T_world_tcp = Eigen::Isometry3d::Identity();
  T_world_tcp.translation() = tcp_world;
  // Tool z down, tool x along world x turned by yaw.
  T_world_tcp.linear() = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                          Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                             .toRotationMatrix();
  return robot.T_world_base().inverse() * T_world_tcp * robot.flange_to_tcp().inverse();
}

Eigen::Isometry3d camera_down_flange_target(const SimRobot& robot, const World& world,
                                            const std::string& camera,
                                            const Eigen::Vector3d& camera_world) {
  // The camera's mounting on the flange, from the model (flange = site tool0).
  const Eigen::Isometry3d T_flange_cam = world.site_pose(world.site_id("tool0")).inverse() *
                                         world.camera_pose(world.camera_id(camera));
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  T_world_cam.translation() = camera_world;
  T_world_cam.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return robot.T_world_base().inverse() * T_world_cam * T_flange_cam.inverse();
}

RobotSurvey survey_robot(const SimRobot& robot, const Eigen::Vector3d& lo,
                         const Eigen::Vector3d& hi, double h) {
  RobotSurvey s;
  s.spacing_m = h;
  s.nx = static_cast<int>(std::floor((hi.x() - lo.x()) / h + 1e-9)) + 1;
  s.ny = static_cast<int>(std::floor((hi.y() - lo.y()) / h + 1e-9)) + 1;
  s.nz = static_cast<int>(std::floor((hi.z() - lo.z()) / h + 1e-9)) + 1;
  Eigen::VectorXd seed =
      robot.inverse_kinematics(tool_down_flange_target(robot, 0.5 * (lo + hi)), std::nullopt)
          .position_rad;
  if (seed.size() != 7) seed = Eigen::VectorXd::Zero(7);
  const Eigen::VectorXd centre_seed = seed;
  int ok = 0;
  double sum = 0.0;
  for (int k = 0; k < s.nz; ++k) {
    for (int j = 0; j < s.ny; ++j) {
      Eigen::VectorXd row_seed = centre_seed;
      for (int i = 0; i < s.nx; ++i) {
        SurveyPose p;
        p.tcp_world = lo + h * Eigen::Vector3d(i, j, k);
        const Eigen::Isometry3d target = tool_down_flange_target(robot, p.tcp_world);
        hal::IkResult r = robot.inverse_kinematics(target, row_seed);
        if (!r.ok) r = robot.inverse_kinematics(target, centre_seed);
        if (r.ok) {
          p.reachable = true;
          p.q = r.position_rad;
          row_seed = p.q;
          const Eigen::Isometry3d nominal_tcp =
              robot.forward_kinematics(p.q) * robot.flange_to_tcp();
          p.actual_tcp = robot.actual_tcp_pose(p.q).translation();
          p.nominal_tcp = nominal_tcp.translation();
          p.error_m = (p.actual_tcp - p.nominal_tcp).norm();
          s.max_error_m = std::max(s.max_error_m, p.error_m);
          sum += p.error_m;
          ++ok;
        }
        s.poses.push_back(p);
      }
    }
  }
  s.ik_success_fraction = static_cast<double>(ok) / static_cast<double>(s.poses.size());
  s.mean_error_m = ok > 0 ? sum / ok : 0.0;
  if (ok >= 3) {
    Eigen::Matrix3Xd nominal(3, ok), actual(3, ok);
    int c = 0;
    for (const SurveyPose& p : s.poses)
      if (p.reachable) nominal.col(c) = p.nominal_tcp, actual.col(c++) = p.actual_tcp;
    const Eigen::Matrix4d T = Eigen::umeyama(nominal, actual, false);
    const Eigen::Matrix3Xd fitted =
        (T.topLeftCorner<3, 3>() * nominal).colwise() + T.topRightCorner<3, 1>();
    const Eigen::VectorXd e = (fitted - actual).colwise().norm();
    s.max_error_after_base_fit_m = e.maxCoeff();
    s.mean_error_after_base_fit_m = e.mean();
  }
  auto at = [&](int i, int j, int k) -> const SurveyPose& {
    return s.poses[static_cast<std::size_t>((k * s.ny + j) * s.nx + i)];
  };
  for (int k = 0; k < s.nz; ++k)
    for (int j = 0; j < s.ny; ++j)
      for (int i = 0; i < s.nx; ++i) {
        const SurveyPose& a = at(i, j, k);
        if (!a.reachable) continue;
        const int nb[3][3] = {{i + 1, j, k}, {i, j + 1, k}, {i, j, k + 1}};
        for (const auto& n : nb) {
          if (n[0] >= s.nx || n[1] >= s.ny || n[2] >= s.nz) continue;
          const SurveyPose& b = at(n[0], n[1], n[2]);
          // Neighbours on the same IK branch only (a branch change moves the arm elsewhere).
          if (!b.reachable || (a.q - b.q).cwiseAbs().maxCoeff() > 0.3) continue;
          s.max_neighbour_difference_m =
              std::max(s.max_neighbour_difference_m, std::abs(a.error_m - b.error_m));
        }
      }
  return s;
}

}  // namespace tracetwin::sim
