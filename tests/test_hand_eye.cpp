// The scanner's hand-eye calibration on the twin: the Kinect mounted off its drawing, the views
// rendered through the scene, the body poses from the simulated tracker.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

#include "tracetwin/core/hand_eye.hpp"
#include "tracetwin/core/scanning.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "tracetwin/sim/sim_tracker.hpp"

using namespace tracetwin;
using Eigen::Isometry3d;
using Eigen::Vector3d;

namespace {
// How far apart two mounts put a point on the optical axis at the scan stand-off: what a mount
// error does to a scan.
double at_standoff_mm(const Isometry3d& a, const Isometry3d& b) {
  const Vector3d p(0.0, 0.0, 0.55);
  return (a * p - b * p).norm() * 1e3;
}

sim::CellConfig box_cell() {
  sim::CellConfig c;
  c.model = std::string(TRACETWIN_SOURCE_DIR) + "/models/cell.xml";
  c.workpiece = std::string(TRACETWIN_SOURCE_DIR) + "/models/workpieces/box_250x120.xml";
  c.task = "top_front_edge";
  return c;
}

// The cell with its robot, tracker and Kinect, the real mount, the drawing's and the views'
// aim: with the true robot–tracker transform (aiming needs no accuracy).
struct TwinCell {
  std::shared_ptr<sim::World> world;
  sim::SimRobot robot;
  sim::SimTracker tracker;
  sim::SimKinect kinect;
  Isometry3d T_true, T_tracker_base;
  core::ScannerCalibration drawing;  // models/ia20/ia20.xml: 37.5, 0, 21 mm, not turned
  TwinCell(const sim::CellConfig& c, std::uint64_t seed,
           const sim::KinectSettings& kinect_settings = {})
      : world(sim::make_world(c, seed)),
        robot(world, sim::SimRobotSettings{}),
        tracker(world, sim::TrackerSettings{}),
        kinect(world, kinect_settings) {
    robot.connect();
    T_true = world->body_pose(world->body_id("scanner")).inverse() *
             world->camera_pose(world->camera_id("kinect_depth"));
    T_tracker_base = world->T_world_tracker().inverse() * robot.T_world_base();
    drawing.T_body_scanner = Isometry3d(Eigen::Translation3d(0.0375, 0.0, 0.021));
  }
  core::HandEyeRun calibrate(const core::ScanParams& scan, const core::HandEyeParams& p) {
    return core::calibrate_scanner_in_place(robot, tracker, kinect, T_tracker_base,
                                            sim::GroundTruth(world).work().translation(), drawing,
                                            scan, 25.0 * M_PI / 180.0, p);
  }
};
}  // namespace

TEST(HandEyeOnTheTwin, RecoversAMountRolledHalfADegreeAndAMillimetreOff) {
  sim::CellConfig c = box_cell();
  // The case: the mount rolled 0.5° and 1 mm off, no draw on top.
  c.errors.scanner_mount =
      Eigen::Translation3d(1e-3, 0.0, 0.0) * Eigen::AngleAxisd(0.5 * M_PI / 180.0, Vector3d::UnitX());
  TwinCell cell(c, 7);
  const Isometry3d& T_true = cell.T_true;
  const core::ScannerCalibration& drawing = cell.drawing;
  ASSERT_GT(at_standoff_mm(drawing.T_body_scanner, T_true), 4.0);  // 0.5° at 0.55 m: 4.8 mm
  const Isometry3d home = cell.robot.flange_pose();
  const core::HandEyeRun run = cell.calibrate(core::ScanParams{}, core::HandEyeParams{});
  const Isometry3d& X = run.result.T_body_scanner;
  std::printf("hand-eye on the twin: %zu views; drawing %.2f mm / %.3f deg off (%.2f mm at the "
              "stand-off), calibrated %.3f mm / %.4f deg (%.3f mm); rms %.3f -> %.3f mm\n",
              run.body_poses.size(), hal::position_distance(drawing.T_body_scanner, T_true) * 1e3,
              hal::rotation_distance(drawing.T_body_scanner, T_true) * 180.0 / M_PI,
              at_standoff_mm(drawing.T_body_scanner, T_true), hal::position_distance(X, T_true) * 1e3,
              hal::rotation_distance(X, T_true) * 180.0 / M_PI, at_standoff_mm(X, T_true),
              run.result.initial_rms_m * 1e3, run.result.rms_m * 1e3);
  EXPECT_EQ(run.body_poses.size(), 10u);
  // The bound: each view's tracked pose is good to ~0.1 mm at the stand-off (README, report.json
  // scan_views[].pose_error) and the fit averages ten of them through a lever of ~1/sin 25°
  // for the depth: 0.1 × 2.4 / √10 × 3 (three sigma) ≈ 0.25 mm; rotations 0.1 mm / 0.55 m
  // (0.01°) likewise. REFERENCE.md section 8 puts a typical depth-camera hand-eye result at
  // ~0.5 mm and 0.1-0.3°.
  EXPECT_LT(hal::position_distance(X, T_true) * 1e3, 0.25);
  EXPECT_LT(at_standoff_mm(X, T_true), 0.3);
  EXPECT_LT(hal::rotation_distance(X, T_true) * 180.0 / M_PI, 0.03);
  // The calibration returns the robot where it found it.
  EXPECT_LT((cell.robot.flange_pose().translation() - home.translation()).norm(), 1e-3);
}

namespace {
// Where a calibrated scanner (mount T, correction c) puts the points of a surface at the
// stand-off facing it, against where they are: the largest error over a 9 × 7 pixel grid.
double points_error_mm(const Isometry3d& T, const core::DepthCorrection& c, const Isometry3d& T_true,
                       const sim::DepthCameraTruth& truth, const hal::CameraIntrinsics& K) {
  const hal::CameraIntrinsics Kt = sim::kinect_true_intrinsics(K, truth);
  double max = 0.0;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 7; ++j) {
      const double u = (K.width - 1) * i / 8.0, v = (K.height - 1) * j / 6.0, z = 0.55;
      const Vector3d real = T_true * Kt.unproject(u, v, z);
      const double reported = z + sim::kinect_distortion_m(truth, Kt, u, v, z);
      max = std::max(max, (T * c.apply(K.unproject(u, v, reported)) - real).norm());
    }
  return max * 1e3;
}
}  // namespace

TEST(HandEyeOnTheTwin, FitsTheCameraFocalLengthPrincipalPointAndDistortionWithTheMount) {
  sim::CellConfig c = box_cell();
  // A Kinect v1 whose focal length is 1.5 % longer than the 580 px it reports, its principal
  // point 4 px right and 3 px up, its distortion 1 mm at 0.6 m in the corners (REFERENCE.md
  // section 8: 575-594 px, several px, several mm at 0.6-1.3 m).
  c.errors.kinect_focal_pct = 1.5;
  c.errors.kinect_principal_px = Eigen::Vector2d(4.0, -3.0);
  c.errors.kinect_distortion_mm = 1.0;
  TwinCell cell(c, 11);
  const auto& world = cell.world;
  double err[2] = {0.0, 0.0};
  for (const bool depth : {true, false}) {
    core::HandEyeParams p;
    p.depth = depth;
    p.angular_thinning = true;
    const core::HandEyeRun run = cell.calibrate(core::ScanParams{}, p);
    const core::HandEyeCalibration& r = run.result;
    err[depth ? 0 : 1] = points_error_mm(r.T_body_scanner, r.depth, cell.T_true,
                                         world->depth_camera_truth(), cell.kinect.intrinsics());
    std::printf("hand-eye %s the camera: focal %+.3f %% (true %+.3f), principal %.2f %.2f px, "
                "radial %.4f /m; points at the stand-off %.3f mm off at most, rms %.3f mm\n",
                depth ? "with" : "without", r.depth.focal_scale * 100.0,
                world->depth_camera_truth().focal_scale * 100.0, r.depth.principal.x() * 580.0,
                r.depth.principal.y() * 580.0, r.depth.radial_per_m, err[depth ? 0 : 1],
                r.rms_m * 1e3);
    if (depth) {
      EXPECT_NEAR(r.depth.focal_scale, 0.015, 0.003);
      // a pixel is a turn of 1/580 rad, which the mount's rotation trades with
      EXPECT_NEAR(r.depth.principal.x() * 580.0, 4.0, 1.5);
      EXPECT_NEAR(r.depth.principal.y() * 580.0, -3.0, 1.5);
    }
  }
  // A depth camera's hand-eye calibration is good to ~0.5 mm (REFERENCE.md section 8). Without
  // the camera in the fit, 1.5 % of focal length alone is 3 mm at the image's edge (0.2 m off
  // the axis).
  EXPECT_LT(err[0], 0.5);
  EXPECT_GT(err[1], 3.0);
}

TEST(HandEyeOnTheTwin, ThinningInImageCellsLeavesNoBiasFromSingleFrameNoise) {
  // Views of one Kinect frame each (1.3 mm of noise per pixel at 0.55 m, REFERENCE.md section
  // 2): cubes of the camera frame cut the noisy surfaces into layers and bias the mount along
  // the optical axis; cells of the image do not.
  sim::CellConfig c = box_cell();
  c.errors.scanner_mount =
      Eigen::Translation3d(1e-3, 0.0, 0.0) * Eigen::AngleAxisd(0.5 * M_PI / 180.0, Vector3d::UnitX());
  double err[2] = {0.0, 0.0};
  for (const bool angular : {true, false}) {
    TwinCell cell(c, 7);
    core::ScanParams one_frame;
    one_frame.frames_per_scan = 1;
    core::HandEyeParams p;
    p.angular_thinning = angular;
    const core::HandEyeRun run = cell.calibrate(one_frame, p);
    err[angular ? 0 : 1] = at_standoff_mm(run.result.T_body_scanner, cell.T_true);
    std::printf("single frames, %s cells: the mount %.3f mm off at the stand-off\n",
                angular ? "image" : "cube", err[angular ? 0 : 1]);
  }
  // The bound of the averaged-frame case above (0.3 mm): ten views' tracked poses, not the
  // depth noise, set it.
  EXPECT_LT(err[0], 0.3);
  EXPECT_GT(err[1], 0.5);  // 0.87 mm measured
}

// A Kinect whose dot-pattern error stays while the camera stays (static_pattern): the frames of
// one pose cannot average it, poses a few millimetres apart can. The box's top scanned from
// straight above its front edge with the true mount, in 5 mm patches against the true height:
// the spread between patches with five sub-poses over +-10 mm is about 1/sqrt(5) of one pose's
// (independent patterns; the white share, already averaged over the frames, sets the floor):
// below 1/1.6, and neither has a common offset.
TEST(ScanOnTheTwin, SubPosesAverageAnErrorThatStaysWhileTheCameraStays) {
  sim::KinectSettings ks;
  ks.static_pattern = true;
  ks.correlated_fraction = 0.7;
  ks.correlation_rows_px = 3;
  TwinCell cell(box_cell(), 3, ks);
  const sim::GroundTruth truth(cell.world);
  const Isometry3d T_world_tracker = truth.T_tracker_world().inverse();
  const sim::TaskCurve edge = truth.curve("top_front_edge");
  const Vector3d top = edge.points[edge.points.size() / 2];  // on the box's top, at its edge
  const Vector3d up = truth.T_tracker_world().linear() * Vector3d::UnitZ();
  const Isometry3d T_world_flange = cell.robot.T_world_base() * cell.robot.flange_pose();
  const Isometry3d T_flange_scanner = T_world_flange.inverse() *
                                      cell.world->body_pose(cell.world->body_id("scanner")) *
                                      cell.T_true;
  core::ScanParams params;
  std::vector<Isometry3d> targets{
      core::scanner_target(top, up, cell.T_tracker_base.translation(), params.standoff_m)};
  std::vector<Isometry3d> flange;
  core::reachable_scan_poses(cell.robot, targets, cell.T_tracker_base.inverse(), T_flange_scanner,
                             params, flange);
  core::ScannerCalibration cal;
  cal.body = "scanner";
  cal.T_body_scanner = cell.T_true;
  auto scatter_mm = [&](int sub_poses) {
    params.sub_poses = sub_poses;
    const auto scans =
        core::acquire_scans(cell.robot, cell.tracker, cell.kinect, flange, cal, params);
    // The box's top within 40 mm of the view's centre: the points within 5 mm of its true
    // height (a window about the truth: one about the highest point would cut the scatter's
    // low tail, the more the more points, and bias the heights up).
    core::Points near;
    const Vector3d c = T_world_tracker * top;
    for (const auto& p : scans.front().points) {
      const Vector3d w = T_world_tracker * p;
      if (std::hypot(w.x() - c.x(), w.y() - c.y()) < 0.04 && std::abs(w.z() - c.z()) < 0.005)
        near.push_back(w);
    }
    EXPECT_GT(near.size(), 500u);
    // Each 5 mm patch's mean height against the true top (the task edge's height): what a
    // face fit over a patch, and a corner point with it, carries. RMS over the patches.
    const double z_true = (T_world_tracker * top).z();
    double sum2 = 0.0, sum = 0.0;
    int patches = 0;
    for (double dx = -0.035; dx <= 0.035; dx += 0.01)
      for (double dy = -0.035; dy <= 0.035; dy += 0.01) {
        double z = 0.0;
        int n = 0;
        for (const auto& w : near)
          if (std::hypot(w.x() - c.x() - dx, w.y() - c.y() - dy) < 0.005) z += w.z(), ++n;
        if (n < 20) continue;
        sum2 += std::pow(z / n - z_true, 2);
        sum += z / n - z_true;
        ++patches;
      }
    EXPECT_GT(patches, 10);
    const double mean = sum / std::max(1, patches);
    const double spread = std::sqrt(std::max(0.0, sum2 / std::max(1, patches) - mean * mean));
    std::printf("%d sub-poses, %d patches: mean offset %.3f mm, spread %.3f mm\n", sub_poses,
                patches, mean * 1e3, spread * 1e3);
    // Unbiased: the common offset within a third of the pattern's spread between patches.
    EXPECT_LT(std::abs(mean), spread / 3.0);
    return spread * 1e3;
  };
  const double one = scatter_mm(1), five = scatter_mm(5);
  EXPECT_LT(five, one / 1.6);
}
