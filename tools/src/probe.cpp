// `tracetwin probe DEVICE SCENARIO --json`: measure one simulated device and print JSON.
#include "probe.hpp"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "images.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"

#include <algorithm>
#include <filesystem>

namespace tracetwin::tools {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

int probe_robot(const LoadedScenario& ls, std::ostream& out) {
  if (ls.scenario.robot.driver != "sim") {
    throw std::invalid_argument("probe robot measures the simulated robot; " + ls.scenario.file +
                                " names driver '" + ls.scenario.robot.driver + "'");
  }
  auto world = sim::make_world(ls.cell, ls.scenario.seed);
  sim::SimRobot robot(world, sim::load_sim_robot_settings(ls.scenario.robot.settings));
  robot.connect();

  // Absolute accuracy over the reachable part of the table (tool down, 1 cm grid, 5-25 cm
  // above the 0.30 m table top).
  const Eigen::Vector3d lo(0.40, -0.25, 0.35), hi(0.80, 0.25, 0.55);
  const auto t_ik = Clock::now();
  const sim::RobotSurvey s = sim::survey_robot(robot, lo, hi, 0.01);
  const double ik_seconds = seconds_since(t_ik);
  // IK alone, timed on the surveyed targets from their neighbours' solutions.
  int solves = 0;
  const auto t_solve = Clock::now();
  Eigen::VectorXd seed = robot.joint_state().position_rad;
  for (const auto& p : s.poses) {
    if (!p.reachable) continue;
    const auto r = robot.inverse_kinematics(sim::tool_down_flange_target(robot, p.tcp_world), seed);
    if (r.ok) seed = r.position_rad;
    ++solves;
  }
  const double solve_seconds = seconds_since(t_solve);
  (void)ik_seconds;

  // Real-time factor while moving: a MOVJ to the table and a 300 mm MOVL at 50 mm/s.
  const double sim_t0 = world->time();
  const auto t_move = Clock::now();
  hal::ToolPoseWaypoint a;
  a.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, -0.15, 0.45));
  a.motion = hal::MotionType::Joint;
  robot.move_to(a);
  hal::ToolPoseWaypoint b;
  b.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, 0.15, 0.45));
  b.speed_m_s = 0.05;
  robot.move_to(b);
  const double move_wall = seconds_since(t_move), move_sim = world->time() - sim_t0;

  out << std::setprecision(6) << "{\n"
      << "  \"joints\": " << robot.joint_names().size() << ",\n  \"joint_names\": [";
  const auto names = robot.joint_names();
  for (std::size_t i = 0; i < names.size(); ++i) out << (i ? ", " : "") << '"' << names[i] << '"';
  out << "],\n"
      << "  \"poses\": " << s.poses.size() << ",\n"
      << "  \"grid_spacing_mm\": " << s.spacing_m * 1e3 << ",\n"
      << "  \"absolute_error_mm\": {\"max\": " << s.max_error_m * 1e3
      << ", \"mean\": " << s.mean_error_m * 1e3 << "},\n"
      << "  \"max_neighbour_difference_mm\": " << s.max_neighbour_difference_m * 1e3 << ",\n"
      << "  \"ik_success_fraction\": " << s.ik_success_fraction << ",\n"
      << "  \"ik_solves_per_second\": " << solves / solve_seconds << ",\n"
      << "  \"simulated_motion_seconds\": " << move_sim << ",\n"
      << "  \"realtime_factor\": " << move_sim / move_wall << "\n}\n";
  return 0;
}

int probe_camera(const LoadedScenario& ls, const std::string& out_dir, std::ostream& out) {
  if (ls.scenario.camera.driver != "sim" || ls.scenario.robot.driver != "sim") {
    throw std::invalid_argument(
        "probe camera measures the simulated Kinect on the simulated "
        "robot; " +
        ls.scenario.file + " names other drivers");
  }
  auto world = sim::make_world(ls.cell, ls.scenario.seed);
  sim::SimRobot robot(world, sim::load_sim_robot_settings(ls.scenario.robot.settings));
  const sim::KinectSettings ks = sim::load_kinect_settings(ls.scenario.camera.settings);
  sim::SimKinect kinect(world, ks);
  robot.connect();
  // Look straight down at the workpiece from 0.63 m above the platform's top: 0.55 m above an
  // 80 mm box (thesis §5.2: the Kinect's stand-off is about 0.5 m).
  const Eigen::Vector3d work = world->site_pose(world->site_id("work_frame")).translation();
  hal::ToolPoseWaypoint scan;
  scan.pose = sim::camera_down_flange_target(robot, *world, ks.camera,
                                             work + Eigen::Vector3d(0.0, 0.0, 0.63));
  scan.motion = hal::MotionType::Joint;
  robot.move_to(scan);

  const int captures = 30;
  std::vector<float> depths;
  std::size_t valid = 0, pixels = 0;
  hal::DepthFrame last;
  const auto t0 = Clock::now();
  for (int i = 0; i < captures; ++i) {
    last = kinect.capture();
    valid += last.points.size();
    pixels += last.pixel_count();
  }
  const double wall = seconds_since(t0);
  for (std::size_t i = 0; i < last.depth_m.size(); ++i)
    if (last.valid[i]) depths.push_back(last.depth_m[i]);
  double median = 0.0;
  if (!depths.empty()) {
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    median = depths[depths.size() / 2];
  }
  std::vector<std::string> files;
  if (!out_dir.empty()) {
    std::filesystem::create_directories(out_dir);
    files = {out_dir + "/depth_mm.png", out_dir + "/depth_preview.png"};
    write_depth_png16(last, files[0]);
    write_depth_preview(last, files[1]);
  }
  out << std::setprecision(6) << "{\n"
      << "  \"width\": " << ks.intrinsics.width << ",\n"
      << "  \"height\": " << ks.intrinsics.height << ",\n"
      << "  \"captures\": " << captures << ",\n"
      << "  \"captures_per_second\": " << captures / wall << ",\n"
      << "  \"valid_fraction\": " << static_cast<double>(valid) / static_cast<double>(pixels)
      << ",\n"
      << "  \"median_depth_m\": " << median << ",\n"
      << "  \"files\": [";
  for (std::size_t i = 0; i < files.size(); ++i) out << (i ? ", " : "") << '"' << files[i] << '"';
  out << "]\n}\n";
  return 0;
}

}  // namespace tracetwin::tools
