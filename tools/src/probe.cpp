// `tracetwin probe DEVICE SCENARIO --json`: measure one simulated device and print JSON.
#include "probe.hpp"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_robot.hpp"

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
  // above the table top).
  const Eigen::Vector3d lo(0.40, -0.25, 0.50), hi(0.80, 0.25, 0.70);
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
  a.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, -0.15, 0.6));
  a.motion = hal::MotionType::Joint;
  robot.move_to(a);
  hal::ToolPoseWaypoint b;
  b.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, 0.15, 0.6));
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

}  // namespace tracetwin::tools
