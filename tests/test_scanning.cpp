// Scan planning (eq. 5.1–5.3) and the scanner's hand-eye calibration on synthetic box scans.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "box_scan.hpp"
#include "path_curves.hpp"
#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/hand_eye.hpp"
#include "tracetwin/core/scanning.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/kinematics.hpp"

using namespace tracetwin;
using Eigen::Isometry3d;
using Eigen::Vector3d;
using Vector6d = Eigen::Matrix<double, 6, 1>;

TEST(ScanPlanning, TargetFrameFollowsEquationFiveTwo) {
  const Vector3d p(0.6, 0.1, 0.3), N = Vector3d(0.1, 0.0, 1.0).normalized(), robot(0, 0, 0.4);
  const Isometry3d T = core::scanner_target(p, N, robot, 0.55);
  const Eigen::Matrix3d R = T.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R.col(2) + N).norm(), 1e-12);                      // looks against the normal
  EXPECT_LT((T.translation() - (p + 0.55 * N)).norm(), 1e-12);  // at the stand-off
  EXPECT_GT(R.col(1).dot((robot - p).normalized()), 0.9);       // image y toward the robot
  // The path point is on the optical axis.
  const Vector3d in_cam = T.inverse() * p;
  EXPECT_NEAR(in_cam.x(), 0.0, 1e-12);
  EXPECT_NEAR(in_cam.y(), 0.0, 1e-12);
  EXPECT_NEAR(in_cam.z(), 0.55, 1e-12);
  EXPECT_THROW(core::scanner_target(p, Vector3d::UnitZ(), p + Vector3d(0, 0, 1), 0.55),
               core::StageError);
}

// A stretch the first scans left without a corner point gets a side view of its own, centred on
// it and tilted toward the side where the cloud has no face (the face beyond the edge): a box's
// top face scanned on the -y side of an edge along x, the view from +y. With the top face on
// neither side known, both sides; longest stretch first, at most max_added_views in all.
TEST(ScanPlanning, AnUnseenStretchGetsASideViewFromTheUnseenSide) {
  core::Points path, top;
  for (int i = 0; i <= 300; ++i) path.emplace_back(0.5 + 1e-3 * i, 0.0, 0.3);
  for (int i = 0; i <= 300; i += 2)
    for (int j = 1; j <= 50; ++j) top.emplace_back(0.5 + 1e-3 * i, -2e-3 * j, 0.3);
  const Vector3d robot(0.0, 0.0, 0.4), up = Vector3d::UnitZ();
  core::ScanParams params;
  const std::vector<std::pair<double, double>> stretches{{0.020, 0.060}, {0.150, 0.250}};
  const auto views = core::plan_added_views(path, stretches, top, robot, up, params);
  ASSERT_EQ(views.size(), 2u);
  // Longest first: centred on the 150-250 mm stretch (x = 0.70), then on 20-60 mm (x = 0.54).
  const std::array<double, 2> centres{0.70, 0.54};
  for (std::size_t k = 0; k < 2; ++k) {
    const Vector3d c = views[k].translation();
    const Vector3d on_axis = views[k] * Vector3d(0, 0, params.standoff_m);
    EXPECT_NEAR(on_axis.x(), centres[k], 1.01e-3) << k;
    EXPECT_NEAR(on_axis.z(), 0.3, 1e-9) << k;
    // From the +y side, tilted side_tilt from up.
    EXPECT_NEAR(c.y(), params.standoff_m * std::sin(params.side_tilt_rad), 1e-9) << k;
    EXPECT_NEAR(c.z() - 0.3, params.standoff_m * std::cos(params.side_tilt_rad), 1e-9) << k;
  }
  // The same face on the +y side: the view from -y.
  core::Points mirrored;
  for (const auto& p : top) mirrored.emplace_back(p.x(), -p.y(), p.z());
  EXPECT_LT(core::plan_added_views(path, {stretches[1]}, mirrored, robot, up, params)
                .front()
                .translation()
                .y(),
            0.0);
  // No cloud near the stretch: both sides, and the budget holds.
  EXPECT_EQ(core::plan_added_views(path, {stretches[1]}, {}, robot, up, params).size(), 2u);
  params.max_added_views = 3;
  EXPECT_EQ(core::plan_added_views(path, stretches, {}, robot, up, params).size(), 3u);
  params.max_added_views = 0;
  EXPECT_TRUE(core::plan_added_views(path, stretches, top, robot, up, params).empty());
}

TEST(ScanPlanning, LongPathsGetSeveralPosesAndStraightOnesLookDown) {
  const Vector3d up = Vector3d::UnitZ(), robot(0, 0, 0.4);
  core::ScanParams sp;
  sp.side_tilt_rad = 0.0;
  // A straight 0.7 m line: three stretches of ≤ 0.3 m, normal = up.
  core::Points line;
  for (double x = 0.3; x <= 1.0 + 1e-9; x += 1e-3) line.emplace_back(x, 0.2, 0.35);
  const auto t = core::plan_scans(line, robot, up, sp);
  ASSERT_EQ(t.size(), 3u);
  for (const auto& T : t) {
    EXPECT_LT((T.linear().col(2) + up).norm(), 1e-9);
    EXPECT_NEAR(T.translation().z(), 0.35 + 0.55, 1e-9);
  }
  EXPECT_NEAR(t[0].translation().x(), 0.3 + 0.7 / 6, 2e-3);
  EXPECT_NEAR(t[2].translation().x(), 1.0 - 0.7 / 6, 2e-3);
  // An arc in a tilted plane: the normal is its plane's, signed up.
  const Isometry3d tilt(Eigen::AngleAxisd(0.3, Vector3d::UnitX()));
  core::Points arc;
  for (double a = 0; a <= M_PI / 2; a += 0.01)
    arc.push_back(tilt * Vector3d(0.1 * std::cos(a), 0.1 * std::sin(a), 0.0) +
                  Vector3d(0.6, 0, 0.3));
  const auto ta = core::plan_scans(arc, robot, up, sp);
  ASSERT_EQ(ta.size(), 1u);
  EXPECT_LT((ta[0].linear().col(2) + tilt.linear().col(2)).norm(), 1e-6);
  // A wave in a vertical plane (freeform_edge's front top edge lies in the front face): its
  // plane's normal is horizontal, and the view is from up made perpendicular to the path.
  core::Points wave;
  for (double x = 0.45; x <= 0.69 + 1e-9; x += 1.5e-3)  // 240 mm, as the wave slab's
    wave.emplace_back(x, 0.1, 0.35 + 0.015 * std::sin(2.0 * M_PI * x / 0.16));
  const auto tw = core::plan_scans(wave, robot, up, sp);
  ASSERT_EQ(tw.size(), 1u);
  EXPECT_GT(-tw[0].linear().col(2).dot(up), std::cos(2.0 * M_PI / 180.0));
  core::ScanParams along_plane = sp;
  along_plane.max_plane_tilt_rad = M_PI / 2;  // off: the plane's normal, a view from the side
  EXPECT_LT(std::abs(core::plan_scans(wave, robot, up, along_plane)[0].linear().col(2).dot(up)),
            0.1);
  // A half rim (Ø150 mm, 236 mm of arc, under max_span) turns 180°: two stretches of ±45°, each
  // viewed at its own centre; a quarter (±45°) stays one.
  core::Points rim, quarter;
  for (double a = -M_PI / 2; a <= M_PI / 2 + 1e-9; a += 0.02) {
    rim.emplace_back(0.65 + 0.075 * std::cos(a), 0.075 * std::sin(a), 0.375);
    if (a <= 0.0 && a >= -M_PI / 2) quarter.push_back(rim.back());
  }
  EXPECT_EQ(core::plan_scans(rim, robot, up, sp).size(), 2u);
  EXPECT_EQ(core::plan_scans(quarter, robot, up, sp).size(), 1u);
  core::ScanParams no_turn_limit = sp;
  no_turn_limit.max_turn_rad = M_PI;
  EXPECT_EQ(core::plan_scans(rim, robot, up, no_turn_limit).size(), 1u);
  // A given normal (from a previous scan) wins.
  const auto tn = core::plan_scans(arc, robot, up, sp, Vector3d(0, 0, 1));
  EXPECT_LT((tn[0].linear().col(2) + up).norm(), 1e-12);
  EXPECT_THROW(core::plan_scans({Vector3d::Zero()}, robot, up, sp), core::StageError);
  // Side views: two per stretch, ± the tilt about the path direction, both at the stand-off.
  core::ScanParams side = sp;
  side.side_tilt_rad = 25.0 * M_PI / 180.0;
  const auto ts = core::plan_scans(line, robot, up, side);
  ASSERT_EQ(ts.size(), 6u);
  for (const auto& T : ts) {
    EXPECT_NEAR(std::acos(-T.linear().col(2).dot(up)), side.side_tilt_rad, 1e-9);
    EXPECT_NEAR(std::abs(T.linear().col(2).x()), 0.0, 1e-9);  // turned about the path (x)
  }
  // The two views of a stretch look from opposite sides of the path (it runs along y = 0.2).
  EXPECT_LT((ts[0].translation().y() - 0.2) * (ts[1].translation().y() - 0.2), 0.0);
  // Eq. 5.3 puts the scanner where eq. 5.2 wants it.
  const Isometry3d T_base_tracker(Eigen::Translation3d(0.1, 0.2, 0.3) *
                                  Eigen::AngleAxisd(0.4, Vector3d::UnitZ()));
  const Isometry3d T_flange_scanner(Eigen::Translation3d(0.0375, -0.1, 0.081));
  const Isometry3d F = core::scan_flange_target(T_base_tracker, ta[0], T_flange_scanner);
  EXPECT_LT(hal::position_distance(T_base_tracker.inverse() * F * T_flange_scanner, ta[0]), 1e-12);
}


namespace {
// Views of the box on its platform at 0.55 m as hand_eye_targets aims them, the camera points as a scanner
// with mount `X` sees them, and the body poses the tracker would report for them. σ 0.5 mm
// along the line of sight: 15 Kinect frames averaged at 0.6 m (1.3 mm each, REFERENCE.md §2,
// half of its variance correlated over the 9 px window and not averaged away: √(0.5/15 + 0.5/9)
// × 1.3 ≈ 0.4 mm).
std::vector<core::HandEyeView> box_views(const std::vector<Isometry3d>& targets,
                                         const Isometry3d& X, std::mt19937_64& rng) {
  std::vector<core::HandEyeView> views;
  for (const Isometry3d& T_tracker_scanner : targets) {
    core::HandEyeView v;
    v.T_tracker_body = T_tracker_scanner * X.inverse();
    const Vector3d eye = T_tracker_scanner.translation();
    core::Points seen = tracetwin::testing::box_scan(eye, 0.5e-3, 0.0, rng);
    std::normal_distribution<double> n(0.0, 0.5e-3);
    for (double x = -0.3; x <= 0.3; x += 3e-3)  // the platform it stands on
      for (double y = -0.25; y <= 0.25; y += 3e-3)
        if (std::abs(x) > tracetwin::testing::kBoxHalf.x() ||
            std::abs(y) > tracetwin::testing::kBoxHalf.y()) {
          const Vector3d p(x, y, 0.0);
          seen.push_back(p + n(rng) * (p - eye).normalized());
        }
    for (const auto& p : seen) v.camera_points.push_back(T_tracker_scanner.inverse() * p);
    views.push_back(std::move(v));
  }
  return views;
}
const Vector3d kCentre(0.0, 0.0, 0.08), kRobot(-0.7, 0.0, 0.4);
const Isometry3d kMount = Eigen::Translation3d(0.0375, 0.0, 0.021) *
                          Eigen::AngleAxisd(0.3 * M_PI / 180.0, Vector3d(1, 1, 0).normalized());
// The drawing's mount: 1.5 mm and 0.8° off (REFERENCE.md section 8: 1-2 mm, 0.5-1°).
const Isometry3d kDrawing = kMount * Eigen::Translation3d(Vector3d(1.0, -1.0, 0.5).normalized() * 1.5e-3) *
                            Eigen::AngleAxisd(0.8 * M_PI / 180.0, Vector3d(1, -2, 1).normalized());
}  // namespace

TEST(HandEye, TheMountThatMakesTheViewsAgreeIsTheRealOne) {
  std::mt19937_64 rng(11);
  const auto targets =
      core::hand_eye_targets(kCentre, Vector3d::UnitZ(), kRobot, 0.55, 25.0 * M_PI / 180.0, 8);
  ASSERT_EQ(targets.size(), 10u);
  for (const auto& T : targets)  // each looks at the centre from the stand-off
    EXPECT_LT((T * Vector3d(0, 0, 0.55) - kCentre).norm(), 1e-9);
  const auto views = box_views(targets, kMount, rng);
  const core::HandEyeCalibration c = core::calibrate_hand_eye(views, kDrawing, {});
  const double mm = hal::position_distance(c.T_body_scanner, kMount) * 1e3;
  const double deg = hal::rotation_distance(c.T_body_scanner, kMount) * 180.0 / M_PI;
  std::printf("hand-eye: drawing %.2f mm / %.2f deg off, calibrated %.3f mm / %.4f deg; views "
              "disagree %.2f -> %.2f mm RMS, %zu matches, sigma %.3f mm\n",
              hal::position_distance(kDrawing, kMount) * 1e3,
              hal::rotation_distance(kDrawing, kMount) * 180.0 / M_PI, mm, deg,
              c.initial_rms_m * 1e3, c.rms_m * 1e3, c.matches, c.sigma.head<3>().maxCoeff() * 1e3);
  // Exact body poses: only the scan noise is left, and the fit's own covariance says how far
  // it leaves the mount: within four of its standard deviations in each direction (the
  // matches' correlation makes the formal figure small), and that far better than the drawing.
  const Vector6d err = [&] {
    const Isometry3d D = kMount.inverse() * c.T_body_scanner;
    Vector6d e;
    e << D.translation(), Eigen::AngleAxisd(D.linear()).angle() * Eigen::AngleAxisd(D.linear()).axis();
    return e;
  }();
  for (int d = 0; d < 6; ++d) EXPECT_LT(std::abs(err[d]), 4.0 * c.sigma[d] + 1e-6) << "axis " << d;
  EXPECT_LT(c.sigma.head<3>().maxCoeff(), 0.1e-3);
  EXPECT_LT(c.sigma.tail<3>().maxCoeff(), 0.02 * M_PI / 180.0);
  EXPECT_GT(c.initial_rms_m, 1.5 * c.rms_m);
  EXPECT_LT(c.rms_m, 1.0e-3);  // point to plane between two views: about σ√2
  // The YAML round trip keeps it.
  core::ScannerCalibration sc;
  sc.T_body_scanner = c.T_body_scanner;
  const std::string file = ::testing::TempDir() + "scanner_calibration.yaml";
  std::ofstream(file) << core::scanner_calibration_yaml(sc);
  const core::ScannerCalibration back = core::read_scanner_calibration(file);
  EXPECT_EQ(back.body, "scanner");
  EXPECT_LT(hal::position_distance(back.T_body_scanner, c.T_body_scanner), 1e-9);
  std::ofstream(file) << "body: scanner\nbody_scanner:\n  xyz_mm: [1, 2]\n";
  try {
    core::read_scanner_calibration(file);
    ADD_FAILURE() << "a two-element xyz_mm was accepted";
  } catch (const hal::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("xyz_mm"), std::string::npos) << e.what();
  }
}

TEST(HandEye, ViewsTurnedAboutOneAxisAreRefused) {
  // Tilted only toward and away from the robot: every turn is about one axis, and a mount
  // shifted along it moves every view alike; nothing can tell.
  std::mt19937_64 rng(12);
  const auto all =
      core::hand_eye_targets(kCentre, Vector3d::UnitZ(), kRobot, 0.55, 25.0 * M_PI / 180.0, 4);
  const std::vector<Isometry3d> targets{all[0], all[2], all[4]};
  try {
    core::calibrate_hand_eye(box_views(targets, kMount, rng), kDrawing, {});
    ADD_FAILURE() << "views turned about one axis were accepted";
  } catch (const core::StageError& e) {
    EXPECT_NE(std::string(e.what()).find("undetermined"), std::string::npos) << e.what();
  }
  EXPECT_THROW(core::calibrate_hand_eye({}, kDrawing, {}), core::StageError);
}

// A right-angle corner (two 100 mm legs, the hand's 2 mm of noise across them) turns 90°, more
// than max_turn's 70°: it is cut at the corner, not at equal lengths, and each leg's side views
// are tilted about that leg (a view tilted about the diagonal would see each face beyond at 45°
// more incidence). Before, a corner stayed one stretch viewed about its diagonal.
TEST(ScanPlanning, ACornerIsCutAtItsCorner) {
  const Vector3d up = Vector3d::UnitZ(), robot(0, 0, 0.4);
  core::Points corner;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> hand(0.0, 0.7e-3);
  for (double u = 0.0; u < 0.1; u += 1e-3) corner.emplace_back(0.55 + u, -0.05 + hand(rng), 0.38);
  for (double u = 0.0; u <= 0.1 + 1e-9; u += 1e-3)
    corner.emplace_back(0.65 + hand(rng), -0.05 + u, 0.38);
  core::ScanParams sp;
  sp.side_tilt_rad = 0.0;
  const auto t = core::plan_scans(corner, robot, up, sp);
  ASSERT_EQ(t.size(), 2u);
  // Each view over its leg's middle (the centre of mass of the leg's points).
  const Vector3d leg1(0.6, -0.05, 0.38), leg2(0.65, 0.0, 0.38);
  const Vector3d p0 = t[0] * Vector3d(0, 0, sp.standoff_m), p1 = t[1] * Vector3d(0, 0, sp.standoff_m);
  EXPECT_LT((p0 - leg1).norm(), 3e-3) << p0.transpose();
  EXPECT_LT((p1 - leg2).norm(), 3e-3) << p1.transpose();
  // Side views about each leg: the first pair turned about x, the second about y.
  sp.side_tilt_rad = 25.0 * M_PI / 180.0;
  const auto ts = core::plan_scans(corner, robot, up, sp);
  ASSERT_EQ(ts.size(), 4u);
  EXPECT_LT(std::abs(ts[0].linear().col(2).x()), 0.05);
  EXPECT_LT(std::abs(ts[2].linear().col(2).y()), 0.05);
  core::ScanParams wide = sp;  // a limit the corner stays within: one stretch, as before
  wide.max_turn_rad = 120.0 * M_PI / 180.0;
  EXPECT_EQ(core::plan_scans(corner, robot, up, wide).size(), 2u);
}

namespace {
// A robot that reaches a flange pose only when the scanner it carries looks at most
// `max_away_deg` beyond the work: the view axis (flange z, from the scanner toward the work) may
// tilt freely with the scanner toward the base (−x) or sideways, the scanner beyond (+x) by at
// most max_away_deg (an arm's reach ends there).
class ViewLimitedRobot final : public hal::Robot {
 public:
  explicit ViewLimitedRobot(double max_away_deg) : max_away_(max_away_deg * M_PI / 180.0) {}
  void connect() override {}
  void disconnect() override {}
  void set_servo(bool) override {}
  bool servo_on() const override { return true; }
  std::vector<std::string> joint_names() const override { return {"j"}; }
  Eigen::VectorXd lower_limits_rad() const override { return Eigen::VectorXd::Constant(1, -1); }
  Eigen::VectorXd upper_limits_rad() const override { return Eigen::VectorXd::Constant(1, 1); }
  Eigen::VectorXd max_speed_rad_s() const override { return Eigen::VectorXd::Constant(1, 1); }
  hal::JointState joint_state() override { return {}; }
  Isometry3d flange_pose() override { return Isometry3d::Identity(); }
  Isometry3d forward_kinematics(const Eigen::VectorXd&) const override {
    return Isometry3d::Identity();
  }
  hal::IkResult inverse_kinematics(const Isometry3d& F,
                                   const std::optional<Eigen::VectorXd>&) const override {
    hal::IkResult r;
    // A camera beyond the work (away from the base at the origin) looks back: its axis has −x.
    const Vector3d view = F.linear().col(2);
    r.ok = std::atan2(-view.x(), -view.z()) <= max_away_ + 1e-9;
    r.position_rad = Eigen::VectorXd::Zero(1);
    if (!r.ok) r.error = "out of reach";
    return r;
  }
  void start(const hal::ToolPoseTrajectory&) override {}
  void start(const hal::JointTrajectory&) override {}
  bool motion_done() override { return true; }
  void wait_motion_done() override {}

 private:
  double max_away_;
};
}  // namespace

// The side views of an edge running along y: one looks from the base's side, one from beyond.
// When the far one is out of reach it is tilted back, and the views say so.
TEST(ScanPlanning, UnreachableSideViewsAreTiltedBackAndReported) {
  core::Points line;
  for (double y = -0.1; y <= 0.1 + 1e-12; y += 0.01) line.emplace_back(0.7, y, 0.4);
  const Vector3d up(0, 0, 1), base(0, 0, 0);
  core::ScanParams sp;
  sp.side_tilt_rad = 25.0 * M_PI / 180.0;
  const Isometry3d I = Isometry3d::Identity();
  for (const double max_away : {30.0, 5.0}) {
    std::vector<Isometry3d> targets = core::plan_scans(line, base, up, sp), flange;
    ASSERT_EQ(targets.size(), 2u);
    std::vector<core::ScanView> views;
    ViewLimitedRobot robot(max_away);
    core::reachable_scan_poses(robot, targets, I, I, sp, flange, &views);
    ASSERT_EQ(views.size(), 2u);
    ASSERT_EQ(flange.size(), 2u);
    int tilted_back = 0;
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_NEAR(views[k].planned_tilt_rad, sp.side_tilt_rad, 1e-9);
      // The path point stays on the optical axis at the stand-off either way.
      EXPECT_LT((targets[k] * Vector3d(0, 0, sp.standoff_m) - Vector3d(0.7, 0, 0.4)).norm(), 1e-9);
      EXPECT_NEAR(std::acos(-targets[k].linear().col(2).dot(up)), views[k].tilt_rad, 1e-9);
      if (views[k].tilt_rad < views[k].planned_tilt_rad - 1e-6) ++tilted_back;
    }
    // Reachable: both as planned. 5° away at most: the far view goes back to half (12.5°,
    // still too far) and then straight down.
    EXPECT_EQ(tilted_back, max_away > 25.0 ? 0 : 1) << max_away;
    if (max_away < 25.0) {
      const auto& far = views[0].tilt_rad < views[1].tilt_rad ? views[0] : views[1];
      EXPECT_NEAR(far.tilt_rad, 0.0, 1e-9);
    }
  }
}

// A far view the arm reaches only when the tilt's direction is swung away from straight beyond
// the work (24° beyond at most): the search finds a view that still sees the face beside the
// path (the tilt kept, swung 20°: cos 20° of its sight; swung 40° it would see the face at
// 71°, beyond max_face_incidence) instead of tilting it back; without the search it is tilted
// back halfway (half the sight).
TEST(ScanPlanning, TheViewSearchFindsASideViewThatStillSeesTheFace) {
  core::Points line;
  for (double y = -0.1; y <= 0.1 + 1e-12; y += 0.01) line.emplace_back(0.7, y, 0.4);
  const Vector3d up(0, 0, 1), base(0, 0, 0);
  core::ScanParams sp;
  const Isometry3d I = Isometry3d::Identity();
  for (const bool search : {true, false}) {
    sp.view_search = search;
    std::vector<Isometry3d> targets = core::plan_scans(line, base, up, sp), flange;
    std::vector<core::ScanView> views;
    ViewLimitedRobot robot(24.0);
    core::reachable_scan_poses(robot, targets, I, I, sp, flange, &views);
    ASSERT_EQ(views.size(), 2u);
    const std::size_t far = views[0].side_view < views[1].side_view ? 0 : 1;
    EXPECT_NEAR(views[1 - far].side_view, 1.0, 1e-9);
    if (search) {
      EXPECT_NEAR(views[far].tilt_rad, sp.side_tilt_rad, 1e-6);
      EXPECT_NEAR(std::abs(views[far].swing_rad), 20.0 * M_PI / 180.0, 1e-9);
      EXPECT_NEAR(views[far].side_view, std::cos(20.0 * M_PI / 180.0), 1e-9);
      EXPECT_NEAR(views[far].standoff_m, sp.standoff_m, 1e-12);
    } else {  // tilted back halfway (12.5° is within the 24°): half the sight
      EXPECT_NEAR(views[far].tilt_rad, 0.5 * sp.side_tilt_rad, 1e-6);
      EXPECT_NEAR(views[far].side_view, 0.5, 1e-9);
    }
    // The path point stays on the optical axis at the view's stand-off.
    EXPECT_LT((targets[far] * Vector3d(0, 0, views[far].standoff_m) - Vector3d(0.7, 0, 0.4)).norm(),
              1e-9);
  }
}

// Merging views (§5.3): a view really off (0.3 / −0.4 / 0.5 mm, which the box's three faces
// fix) is pulled onto the first; two views of one flat face, already in place, are left as
// tracked (an ICP between them can only slide along the face).
TEST(ScanMerge, AViewThatIsOffIsPulledInAFaceThatCannotFixItIsLeftAlone) {
  std::mt19937_64 rng(5);
  core::ScanParams merging;
  merging.merge_icp = true;
  const Vector3d eye1(-0.3, -0.4, 0.6), eye2(0.3, -0.4, 0.6);
  const Vector3d off(0.3e-3, -0.4e-3, 0.5e-3);
  {
    std::vector<core::Scan> scans(2);
    scans[0].points = tracetwin::testing::box_scan(eye1, 0.5e-3, 0.0, rng);
    const core::Points truth = tracetwin::testing::box_scan(eye2, 0.5e-3, 0.0, rng);
    for (const auto& p : truth) scans[1].points.push_back(p + off);
    core::merge_scans(scans, merging);
    std::cout << "box: tracked rms " << scans[1].merge_tracked_rms_m * 1e3 << " mm, icp "
              << scans[1].merge_rms_m * 1e3 << " mm, moved " << scans[1].merge_move_m * 1e3
              << " mm, applied " << scans[1].merge_applied << "\n";
    ASSERT_TRUE(scans[1].merge_applied);
    double e2 = 0.0;
    for (std::size_t i = 0; i < truth.size(); ++i)
      e2 += (scans[1].points[i] - truth[i]).squaredNorm();
    EXPECT_LT(std::sqrt(e2 / static_cast<double>(truth.size())), 0.15e-3);
  }
  {
    const double top = 2.0 * tracetwin::testing::kBoxHalf.z();
    auto face = [&](const Vector3d& eye) {
      core::Points f;
      for (const auto& p : tracetwin::testing::box_scan(eye, 0.5e-3, 0.0, rng))
        if (p.z() > top - 2e-3) f.push_back(p);
      return f;
    };
    std::vector<core::Scan> scans(2);
    scans[0].points = face(eye1);
    scans[1].points = face(eye2);
    const core::Points before = scans[1].points;
    core::merge_scans(scans, merging);
    std::cout << "face: tracked rms " << scans[1].merge_tracked_rms_m * 1e3 << " mm, icp "
              << scans[1].merge_rms_m * 1e3 << " mm, moved " << scans[1].merge_move_m * 1e3
              << " mm, applied " << scans[1].merge_applied << "\n";
    EXPECT_FALSE(scans[1].merge_applied);
    EXPECT_EQ(scans[1].points, before);
  }
}

// Four views whose scanner body the tracker fitted with 0.10-0.12 mm mean marker error and one
// at 0.26 mm (a marker half hidden there, its pose 1.9 mm off at the stand-off on the twin):
// that one is left out, says why, and its points stay out of the merged cloud; at 1.2 times
// the median a view stays; with two views there is no median to judge by, and 0 turns it off.
TEST(ScanMerge, AViewWhoseBodyTheTrackerFitsPoorlyIsLeftOut) {
  std::vector<core::Scan> scans(5);
  const double error_mm[] = {0.10, 0.26, 0.11, 0.12, 0.102};
  for (std::size_t k = 0; k < scans.size(); ++k) {
    scans[k].body_marker_error_m = 1e-3 * error_mm[k];
    scans[k].points = {Vector3d(0.01 * static_cast<double>(k), 0.0, 0.0)};
  }
  const std::vector<std::size_t> out = core::leave_out_poorly_tracked(scans, 1.5);
  ASSERT_EQ(out, std::vector<std::size_t>{1});
  EXPECT_NE(scans[1].left_out.find("2.36 times"), std::string::npos) << scans[1].left_out;
  EXPECT_TRUE(scans[3].left_out.empty());
  const core::Points merged = core::merge_scans(scans, core::ScanParams{});
  EXPECT_EQ(merged.size(), 4u);
  for (const auto& p : merged) EXPECT_GT(std::abs(p.x() - 0.01), 1e-9);
  EXPECT_TRUE(core::poorly_tracked(scans, scans[1], 1.5));
  EXPECT_FALSE(core::poorly_tracked(scans, scans[3], 1.5));
  std::vector<core::Scan> two(scans.begin(), scans.begin() + 2);
  two[1].left_out.clear();
  EXPECT_TRUE(core::leave_out_poorly_tracked(two, 1.5).empty());
  std::vector<core::Scan> off(scans.begin(), scans.end());
  off[1].left_out.clear();
  EXPECT_TRUE(core::leave_out_poorly_tracked(off, 0.0).empty());
}

// The merge keeps only what the cloud stage crops to: with a box, the points inside it, in the
// scans' order, and none of a view left out; the cloud then holds the same points it would
// have cropped from the whole merge (the default report is unchanged by it).
TEST(ScanMerge, WithABoxOnlyThePointsInsideItAreCopied) {
  std::vector<core::Scan> scans(3);
  for (std::size_t k = 0; k < scans.size(); ++k)
    for (int i = 0; i < 10; ++i)
      scans[k].points.push_back(Vector3d(0.1 * i, 0.01 * static_cast<double>(k), 0.0));
  scans[1].left_out = "poorly tracked";
  const Eigen::AlignedBox3d box(Vector3d(0.15, -1.0, -1.0), Vector3d(0.45, 1.0, 1.0));
  const core::Points all = core::merge_scans(scans, core::ScanParams{});
  const core::Points kept = core::merge_scans(scans, core::ScanParams{}, &box);
  core::Points want;
  for (const auto& p : all)
    if (box.contains(p)) want.push_back(p);
  ASSERT_EQ(all.size(), 20u);
  ASSERT_EQ(kept.size(), 6u);  // x = 0.2, 0.3, 0.4 of scans 0 and 2
  EXPECT_EQ(kept, want);
}
