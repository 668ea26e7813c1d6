// `tracetwin probe DEVICE SCENARIO --json`: measure one simulated device and print JSON.
#include "probe.hpp"
#include "json_text.hpp"
#include "twin_operator.hpp"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include <fstream>
#include "images.hpp"
#include "tracetwin/core/calibration.hpp"
#include "tracetwin/core/correction.hpp"
#include "tracetwin/core/execution.hpp"
#include "tracetwin/core/pipeline.hpp"
#include "tracetwin/core/program.hpp"
#include "tracetwin/core/robot_calibration.hpp"
#include "tracetwin/core/scanning.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/operator.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "tracetwin/sim/sim_tracker.hpp"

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
  if (!ls.twin) return probe_robot_device(ls, out);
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
  const sim::RobotSurvey s = sim::survey_robot(robot, lo, hi, 0.01);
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

  using json = nlohmann::ordered_json;
  out << json_text(
      json{{"joints", robot.joint_names().size()},
           {"joint_names", robot.joint_names()},
           {"poses", s.poses.size()},
           {"grid_spacing_mm", figure(s.spacing_m * 1e3)},
           {"absolute_error_mm",
            {{"max", figure(s.max_error_m * 1e3)}, {"mean", figure(s.mean_error_m * 1e3)}}},
           {"after_base_calibration_mm",
            {{"max", figure(s.max_error_after_base_fit_m * 1e3)},
             {"mean", figure(s.mean_error_after_base_fit_m * 1e3)}}},
           {"max_neighbour_difference_mm", figure(s.max_neighbour_difference_m * 1e3)},
           {"ik_success_fraction", figure(s.ik_success_fraction)},
           {"ik_solves_per_second", figure(solves / solve_seconds)},
           {"simulated_motion_seconds", figure(move_sim)},
           {"realtime_factor", figure(move_sim / move_wall)}});
  return 0;
}

int probe_camera(const LoadedScenario& ls, const std::string& out_dir, std::ostream& out) {
  if (!ls.twin) return probe_camera_device(ls, out);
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
  // One capture first, untimed: the renderer's first frame and the noise tables are one-off
  // costs; the figure is the steady rate.
  hal::DepthFrame last = kinect.capture();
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
  out << json_text(nlohmann::ordered_json{
      {"width", ks.intrinsics.width},
      {"height", ks.intrinsics.height},
      {"captures", captures},
      {"captures_per_second", figure(captures / wall)},
      {"valid_fraction", figure(static_cast<double>(valid) / static_cast<double>(pixels))},
      {"median_depth_m", figure(median)},
      {"files", files}});
  return 0;
}

int probe_tracker(const LoadedScenario& ls, double seconds, bool still, std::ostream& out) {
  if (!ls.twin) return probe_tracker_device(ls, seconds, out);
  if (ls.scenario.tracker.driver != "sim") {
    throw std::invalid_argument("probe tracker measures the simulated tracker; " +
                                ls.scenario.file + " names driver '" + ls.scenario.tracker.driver +
                                "'");
  }
  if (!(seconds > 0.0)) throw std::invalid_argument("--seconds must be > 0");
  auto world = sim::make_world(ls.cell, ls.scenario.seed);
  sim::SimRobot robot(world, sim::load_sim_robot_settings(ls.scenario.robot.settings));
  const sim::TrackerSettings ts = sim::load_tracker_settings(ls.scenario.tracker.settings);
  sim::SimTracker tracker(world, ts);
  sim::Operator op(world, ls.operator_settings);
  const sim::GroundTruth gt(world);
  if (still) {
    op.hold(Eigen::Vector3d(0.55, 0.25, 0.45), 0.3);  // beside the workpiece, tilted 17°
  } else {
    op.start(gt.curve(ls.cell.task));
  }
  const int frames = std::max(1, static_cast<int>(std::lround(seconds * ts.rate_hz)));
  std::vector<std::vector<hal::RigidBodySample>> samples(ts.bodies.size());
  std::vector<std::vector<Eigen::Isometry3d>> truth(ts.bodies.size());
  const Eigen::Isometry3d T_tracker_world = world->T_world_tracker().inverse();
  const double sim0 = world->time();
  const auto t0 = Clock::now();
  for (int k = 0; k < frames; ++k) {
    const hal::TrackerFrame f = tracker.next_frame();
    for (std::size_t b = 0; b < ts.bodies.size(); ++b) {
      samples[b].push_back(f.bodies[b]);
      truth[b].push_back(T_tracker_world * world->body_pose(world->body_id(ts.bodies[b].body)));
    }
  }
  const double wall = seconds_since(t0), simulated = world->time() - sim0;
  nlohmann::ordered_json bodies = nlohmann::ordered_json::array();
  for (std::size_t b = 0; b < ts.bodies.size(); ++b) {
    const auto& s = samples[b];
    int valid = 0, outliers = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Vector4d qsum = Eigen::Vector4d::Zero();
    for (std::size_t k = 0; k < s.size(); ++k) {
      if (!s[k].valid) continue;
      ++valid;
      mean += s[k].pose.translation();
      Eigen::Quaterniond q(s[k].pose.linear());
      Eigen::Vector4d qv(q.w(), q.x(), q.y(), q.z());
      if (qsum.dot(qv) < 0) qv = -qv;
      qsum += qv;
      if ((s[k].pose.translation() - truth[b][k].translation()).norm() > 5e-3) ++outliers;
    }
    double pos_var = 0.0, rot_var = 0.0;
    if (valid > 0) {
      mean /= valid;
      const Eigen::Vector4d qm = qsum.normalized();
      Eigen::Isometry3d Rm = Eigen::Isometry3d::Identity();
      Rm.linear() = Eigen::Quaterniond(qm[0], qm[1], qm[2], qm[3]).toRotationMatrix();
      for (const auto& x : s) {
        if (!x.valid) continue;
        pos_var += (x.pose.translation() - mean).squaredNorm() / 3.0;
        rot_var += std::pow(hal::rotation_distance(x.pose, Rm), 2);
      }
      pos_var /= std::max(1, valid - 1);
      rot_var /= std::max(1, valid - 1);
    }
    bodies.push_back(
        {{"name", ts.bodies[b].name},
         {"frames", s.size()},
         {"valid_fraction", figure(static_cast<double>(valid) / static_cast<double>(s.size()))},
         {"position_std_mm", figure(std::sqrt(pos_var) * 1e3)},
         {"rotation_std_deg", figure(std::sqrt(rot_var) * 180.0 / M_PI)},
         {"outliers", outliers}});
  }
  out << json_text(nlohmann::ordered_json{{"rate_hz", figure(ts.rate_hz)},
                                          {"seconds", figure(simulated)},
                                          {"static", still},
                                          {"realtime_factor", figure(simulated / wall)},
                                          {"bodies", bodies}},
                   2);
  return 0;
}

namespace {
// The operator sets the tip on the table beside the workpiece and turns the pen about it.
core::PivotCalibration pivot_in_twin(sim::Operator& op, hal::Tracker& tracker,
                                     const std::string& pen_body) {
  twin_operator::pivot(op);
  std::vector<hal::RigidBodySample> pen;
  while (!op.done()) pen.push_back(tracker.next_frame().body(pen_body));
  op.hold(twin_operator::pen_away());
  return core::pivot_calibrate(pen);
}
}  // namespace

int calibrate_pen(const LoadedScenario& ls, std::ostream& out) {
  if (ls.scenario.tracker.driver != "sim")
    throw std::invalid_argument("calibrate pen pivots the twin's pen; " + ls.scenario.file +
                                " names tracker driver '" + ls.scenario.tracker.driver +
                                "': a real pen is calibrated by the run's pen calibration stage");
  auto world = sim::make_world(ls.cell, ls.scenario.seed);
  sim::SimRobot robot(world, sim::load_sim_robot_settings(ls.scenario.robot.settings));
  sim::SimTracker tracker(world, sim::load_tracker_settings(ls.scenario.tracker.settings));
  sim::Operator op(world, ls.operator_settings);
  const core::PivotCalibration c = pivot_in_twin(op, tracker, ls.setup.pen_body);
  const Eigen::Vector3d tip = c.tip_offset * 1e3, pivot = c.pivot_point * 1e3;
  out << json_text(nlohmann::ordered_json{
      {"tip_offset_mm", {figure(tip.x()), figure(tip.y()), figure(tip.z())}},
      {"pivot_point_mm", {figure(pivot.x()), figure(pivot.y()), figure(pivot.z())}},
      {"rms_residual_mm", figure(c.rms_residual_m * 1e3)},
      {"max_residual_mm", figure(c.max_residual_m * 1e3)},
      {"samples", c.samples},
      {"rejected", c.rejected},
      // against the twin's real tip (cell.errors.pen_tip)
      {"tip_error_mm",
       figure((c.tip_offset - world->site_offset(world->site_id("pen_tip"))).norm() * 1e3)}});
  return 0;
}

int calibrate_robot(const LoadedScenario& ls, int poses, const std::string& out_file,
                    std::ostream& out) {
  hal::SharedResources shared;
  const auto registry = make_registry();
  auto robot = registry.create_robot(ls.scenario, shared);
  auto tracker = registry.create_tracker(ls.scenario, shared);
  robot->connect();
  // Poses around where the robot stands (its home pose, tool over the table), ±12 cm and up
  // to 25° of tilt.
  const Eigen::Isometry3d centre = robot->flange_pose();
  const auto plan = core::plan_calibration_poses(*robot, centre, poses, 0.12, 25.0 * M_PI / 180.0,
                                                 ls.scenario.seed);
  const auto rec = core::record_calibration(*robot, *tracker, plan, "tool", 0.25);
  const core::RobotTrackerCalibration c = core::calibrate_robot_tracker(rec.A, rec.B);
  core::check_calibration_residual(c, ls.setup.calibration_max_rms_m);
  const std::string yaml = core::robot_calibration_yaml(c);
  std::filesystem::create_directories(std::filesystem::path(out_file).parent_path());
  std::ofstream f(out_file);
  if (!(f << yaml)) throw std::runtime_error("cannot write " + out_file);
  out << yaml << "# poses planned " << plan.size() << ", measured " << rec.A.size()
      << ", skipped (tool not tracked) " << rec.skipped << "\n# written to " << out_file << "\n";
  return 0;
}

}  // namespace tracetwin::tools

namespace tracetwin::tools {

int calibrate_scanner(const LoadedScenario& ls, const std::string& out_file, std::ostream& out,
                      std::ostream& progress) {
  const auto devices = make_devices(ls);
  const auto& world = devices->world;
  auto& robot = devices->robot;
  auto& tracker = devices->tracker;
  auto& camera = devices->camera;
  robot->connect();
  if (!robot->servo_on()) robot->set_servo(true);
  const core::PipelineSetup& setup = ls.setup;
  // The robot–tracker calibration aims the views: from its file, else measured now.
  core::RobotTrackerCalibration cal;
  if (setup.robot_calibration) {
    cal = *setup.robot_calibration;
  } else {
    progress << "tracetwin: robot-tracker calibration (" << setup.calibration_poses << " poses)\n";
    cal = core::calibrate_robot_in_place(*robot, *tracker, setup.tool_body, setup.calibration_poses,
                                         setup.calibration_spread_m, setup.calibration_tilt_rad,
                                         setup.seed, setup.calibration_max_rms_m);
  }
  if (setup.work_body.empty())
    throw std::runtime_error("calibrate scanner aims at the tracked work body: work_body is empty");
  const hal::RigidBodySample work = tracker->measure(setup.work_body, 0.3);
  if (!work.valid)
    throw std::runtime_error("the tracker does not see the work body '" + setup.work_body + "'");
  const core::HandEyeRun run = core::calibrate_scanner_in_place(
      *robot, *tracker, *camera, cal.T_tracker_base, work.pose.translation(), setup.scanner,
      ls.pipeline.scan, setup.hand_eye_tilt_rad, setup.hand_eye,
      [&](const std::string& m) { progress << "tracetwin: scanner calibration: " << m << "\n"; });
  const core::HandEyeCalibration& r = run.result;
  core::ScannerCalibration c = setup.scanner;
  c.T_body_scanner = r.T_body_scanner;
  const std::string yaml = core::scanner_calibration_yaml(c);
  if (!std::filesystem::path(out_file).parent_path().empty())
    std::filesystem::create_directories(std::filesystem::path(out_file).parent_path());
  std::ofstream f(out_file);
  if (!(f << yaml)) throw std::runtime_error("cannot write " + out_file);
  auto mm = [](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return hal::position_distance(a, b) * 1e3;
  };
  auto deg = [](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return hal::rotation_distance(a, b) * 180.0 / M_PI;
  };
  out << yaml << std::setprecision(4) << "# views " << run.body_poses.size() << ", matches "
      << r.matches << ", iterations " << r.iterations << "; views' disagreement "
      << r.initial_rms_m * 1e3 << " mm RMS with the drawing's mount, " << r.rms_m * 1e3
      << " mm after\n# change from the drawing: "
      << mm(r.T_body_scanner, setup.scanner.T_body_scanner) << " mm, "
      << deg(r.T_body_scanner, setup.scanner.T_body_scanner) << " deg\n";
  if (world) {  // only the twin knows the real mount: the model's camera in the scanner body
    const Eigen::Isometry3d T_true = world->body_pose(world->body_id(setup.scanner.body)).inverse() *
                                     world->camera_pose(world->camera_id("kinect_depth"));
    out << "# against the twin's real mount: drawing " << mm(setup.scanner.T_body_scanner, T_true)
        << " mm / " << deg(setup.scanner.T_body_scanner, T_true) << " deg, calibrated "
        << mm(r.T_body_scanner, T_true) << " mm / " << deg(r.T_body_scanner, T_true) << " deg\n";
  }
  out << "# written to " << out_file << "\n";
  return 0;
}

}  // namespace tracetwin::tools
