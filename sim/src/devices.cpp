#include "tracetwin/sim/devices.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include "tracetwin/hal/rotation.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "tracetwin/sim/sim_tracker.hpp"

namespace tracetwin::sim {

namespace {
// A pen tip is 0.3-1 mm off its drawing from mounting and wear (REFERENCE.md section 8).
constexpr double kPenTipSigmaMm = 0.5;
constexpr double kToolTcpSigmaMm = 0.5;  // the same for the robot's tool
// A depth camera mounted by drawing: ~1-2 mm, ~0.5-1° (REFERENCE.md section 8); per axis.
constexpr double kScannerMountSigmaMm = 0.8;
constexpr double kScannerMountSigmaDeg = 0.4;
// Kinect v1: focal 575-594 px against the 580 px data sheet, principal point several px; a
// static distortion of several mm at 0.6-1.3 m (REFERENCE.md section 8). Realistic values for
// a scenario to set are 1 %, 3 px and 1 mm; the defaults stay 0 until the hand-eye fit of the
// camera (core/hand_eye, `depth`) meets the run's 1 mm budget with them (0.9 mm max at the
// stand-off on the twin today).
constexpr double kKinectFocalSigmaPct = 0.0;
constexpr double kKinectPrincipalSigmaPx = 0.0;
constexpr double kKinectDistortionMm = 0.0;
// A motion-capture wand calibration of a small volume leaves a sub-millimetre mean 3D error
// (REFERENCE.md section 8, OptiTrack Motive's calibration residuals): 0.3 mm RMS over the
// cell's tracked volume measures a 100 mm move about 0.1 mm off (thesis Table 4.1: 0.14-0.31).
constexpr double kTrackerCalibrationMm = 0.3;

}  // namespace

CellConfig load_cell(hal::ConfigSection cell) {
  CellConfig c;
  c.model = cell.existing_file("model", "../models/cell.xml");
  c.workpiece = cell.existing_file("workpiece", "../models/workpieces/box_250x120.xml");
  c.task = cell.text("task", "top_front_edge");
  // A platform pose: xyz_mm and rpy_deg (fixed-axis roll, pitch, yaw).
  auto platform_pose = [&](const char* key) {
    auto p = cell.section(key);
    const Eigen::Vector3d xyz = 1e-3 * p.vector3("xyz_mm", Eigen::Vector3d(650, 0, 300));
    const Eigen::Vector3d rpy = M_PI / 180.0 * p.vector3("rpy_deg", Eigen::Vector3d::Zero());
    p.finish();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = xyz;
    T.linear() = hal::rpy_rotation(rpy);
    return T;
  };
  if (cell.has("work_pose")) {
    c.work_pose_set = true;
    c.T_world_work = platform_pose("work_pose");
  }
  if (cell.has("work_pose_after_programming"))
    c.T_world_work_moved = platform_pose("work_pose_after_programming");
  auto e = cell.section("errors");
  // A point's error: `key: {xyz_mm}` set exactly, `key_sigma: {mm}` drawn per axis on top.
  auto point_error = [&e](const std::string& key, double default_sigma_mm, Eigen::Vector3d& at,
                          double& sigma_m) {
    auto set = e.section(key);
    at = 1e-3 * set.vector3("xyz_mm", Eigen::Vector3d::Zero());
    set.finish();
    auto sigma = e.section(key + "_sigma");
    sigma_m = 1e-3 * sigma.number("mm", default_sigma_mm, 0.0, 20.0);
    sigma.finish();
  };
  point_error("pen_tip", kPenTipSigmaMm, c.errors.pen_tip_m, c.errors.pen_tip_sigma_m);
  point_error("tool_tcp", kToolTcpSigmaMm, c.errors.tool_tcp_m, c.errors.tool_tcp_sigma_m);
  auto mount = e.section("scanner_mount");
  c.errors.scanner_mount.translation() = 1e-3 * mount.vector3("xyz_mm", Eigen::Vector3d::Zero());
  c.errors.scanner_mount.linear() =
      hal::rpy_rotation(M_PI / 180.0 * mount.vector3("rpy_deg", Eigen::Vector3d::Zero()));
  mount.finish();
  auto mount_sigma = e.section("scanner_mount_sigma");
  c.errors.scanner_mount_sigma_m = 1e-3 * mount_sigma.number("mm", kScannerMountSigmaMm, 0.0, 50.0);
  c.errors.scanner_mount_sigma_rad =
      M_PI / 180.0 * mount_sigma.number("deg", kScannerMountSigmaDeg, 0.0, 20.0);
  mount_sigma.finish();
  auto kinect = e.section("kinect");
  c.errors.kinect_focal_pct = kinect.number("focal_pct", 0.0, -10.0, 10.0);
  c.errors.kinect_principal_px = kinect.vector2("principal_px", Eigen::Vector2d::Zero(), 50.0);
  c.errors.kinect_distortion_mm = kinect.number("distortion_mm", kKinectDistortionMm, -20.0, 20.0);
  c.errors.tracker_calibration_m =
      1e-3 * e.number("tracker_calibration_mm", kTrackerCalibrationMm, 0.0, 20.0);
  kinect.finish();
  auto kinect_sigma = e.section("kinect_sigma");
  c.errors.kinect_focal_sigma_pct =
      kinect_sigma.number("focal_pct", kKinectFocalSigmaPct, 0.0, 10.0);
  c.errors.kinect_principal_sigma_px =
      kinect_sigma.number("principal_px", kKinectPrincipalSigmaPx, 0.0, 50.0);
  kinect_sigma.finish();
  e.finish();
  cell.finish();
  return c;
}

std::shared_ptr<World> make_world(const CellConfig& cell, std::uint64_t seed) {
  WorldConfig wc;
  wc.cell_model = cell.model;
  wc.workpiece = cell.workpiece;
  wc.seed = seed;
  wc.keep_model_work_pose = !cell.work_pose_set;
  wc.T_world_work = cell.T_world_work;
  auto world = std::make_shared<World>(wc);
  GroundTruth(world).curve_in_workpiece(cell.task, 1e-2);  // throws naming the known curves
  // The real pen tip and tool tip: the drawings', off by the set error and a seeded draw
  // (each stream with its own distribution: one caches a draw between calls).
  auto move_site = [&](const char* site, const char* stream, const Eigen::Vector3d& at,
                       double sigma_m) {
    const int id = world->site_id(site);
    std::mt19937_64 rng = world->rng(stream);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Vector3d d = at;
    for (int a = 0; a < 3; ++a) d[a] += sigma_m * n(rng);
    world->set_site_offset(id, world->site_offset(id) + d);
  };
  move_site("pen_tip", "cell.errors.pen_tip", cell.errors.pen_tip_m, cell.errors.pen_tip_sigma_m);
  move_site("tcp", "cell.errors.tool_tcp", cell.errors.tool_tcp_m, cell.errors.tool_tcp_sigma_m);
  // The Kinect's real optical frame: the drawing's, off by the set error and a seeded draw;
  // the projector (its shadow is modelled in the camera's frame) moves with it.
  const int cam = world->camera_id("kinect_depth");
  std::mt19937_64 mrng = world->rng("cell.errors.scanner_mount");
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d dt, dr;
  for (int a = 0; a < 3; ++a) dt[a] = cell.errors.scanner_mount_sigma_m * n(mrng);
  for (int a = 0; a < 3; ++a) dr[a] = cell.errors.scanner_mount_sigma_rad * n(mrng);
  Eigen::Isometry3d E = cell.errors.scanner_mount;
  E.translation() += dt;
  E.linear() = E.linear() * hal::rpy_rotation(dr);
  const Eigen::Isometry3d T_drawing = world->camera_offset(cam);
  const Eigen::Isometry3d T_true = T_drawing * E;
  world->set_camera_offset(cam, T_true);
  const int projector = world->site_id("kinect_projector");
  world->set_site_offset(projector,
                         T_true * (T_drawing.inverse() * world->site_offset(projector)));
  // The depth camera's true intrinsics and distortion.
  std::mt19937_64 krng = world->rng("cell.errors.kinect");
  std::normal_distribution<double> kn(0.0, 1.0);
  DepthCameraTruth dt_truth;
  dt_truth.focal_scale =
      1e-2 * (cell.errors.kinect_focal_pct + cell.errors.kinect_focal_sigma_pct * kn(krng));
  dt_truth.principal_px = cell.errors.kinect_principal_px;
  for (int a = 0; a < 2; ++a)
    dt_truth.principal_px[a] += cell.errors.kinect_principal_sigma_px * kn(krng);
  dt_truth.distortion_m = 1e-3 * cell.errors.kinect_distortion_mm;
  world->set_depth_camera_truth(dt_truth);
  world->set_tracker_calibration_rms_m(cell.errors.tracker_calibration_m);
  return world;
}

std::shared_ptr<World> shared_world(const hal::DeviceContext& c) {
  return c.shared.get_or_create<World>(
      "sim.world", [&] { return make_world(load_cell(c.scenario.cell), c.scenario.seed); });
}

void register_devices(hal::DeviceRegistry& registry) {
  registry.add_tracker(
      "sim", {"simulated optical tracker (six cameras, MuJoCo ray casts)",
              [](hal::ConfigSection s, const hal::Scenario&) { load_tracker_settings(s); },
              [](const hal::DeviceContext& c) -> std::unique_ptr<hal::Tracker> {
                return std::make_unique<SimTracker>(shared_world(c),
                                                    load_tracker_settings(c.device.settings));
              }});
  registry.add_camera("sim",
                      {"simulated Kinect v1 (EGL depth render + noise model)",
                       [](hal::ConfigSection s, const hal::Scenario&) { load_kinect_settings(s); },
                       [](const hal::DeviceContext& c) -> std::unique_ptr<hal::DepthCamera> {
                         return std::make_unique<SimKinect>(
                             shared_world(c), load_kinect_settings(c.device.settings));
                       }});
  registry.add_robot(
      "sim", {"simulated Motoman IA20 (MuJoCo position servos)",
              [](hal::ConfigSection s, const hal::Scenario&) { load_sim_robot_settings(s); },
              [](const hal::DeviceContext& c) -> std::unique_ptr<hal::Robot> {
                return std::make_unique<SimRobot>(shared_world(c),
                                                  load_sim_robot_settings(c.device.settings));
              }});
}

}  // namespace tracetwin::sim
