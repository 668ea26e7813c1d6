// The IA20 cell in MuJoCo and the simulated robot (REFERENCE.md §1; thesis §2.3, §3.4, §8.1).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>

#include <mujoco/mujoco.h>

#include "sim_fixtures.hpp"
#include "tracetwin/core/geometry.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/motion.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_robot.hpp"

using namespace tracetwin;

namespace {
const std::string kModels = std::string(TRACETWIN_SOURCE_DIR) + "/models";

std::shared_ptr<sim::World> make_world(const std::string& workpiece = "box_250x120",
                                       std::uint64_t seed = 1) {
  sim::CellConfig c;
  c.model = kModels + "/cell.xml";
  c.workpiece = kModels + "/workpieces/" + workpiece + ".xml";
  c.task = workpiece == "cylinder_150"    ? "top_edge"
           : workpiece == "freeform_wave" ? "front_top_edge"
           : workpiece == "l_part_200x160" ? "inner_corner"
                                           : "top_front_edge";
  return sim::make_world(c, seed);
}

sim::SimRobotSettings exact() {
  return tracetwin::testing::exact_robot();
}

Eigen::VectorXd random_q(std::mt19937_64& rng, const hal::SerialChain& c, double e_joint,
                         double margin = 0.1) {
  Eigen::VectorXd q(7);
  for (int j = 0; j < 7; ++j) {
    std::uniform_real_distribution<double> u(c.joints()[j].lower_rad + margin,
                                             c.joints()[j].upper_rad - margin);
    q[j] = u(rng);
  }
  q[2] = e_joint;
  return q;
}
}  // namespace

TEST(CellModel, EveryWorkpieceLoadsAndRandomControlsRaiseNoWarning) {
  // Menagerie-style smoke test: 1 s of random controls in the joint ranges.
  for (const char* wp :
       {"box_250x120", "cylinder_150", "cube_100", "plate_300x200", "freeform_wave"}) {
    auto w = make_world(wp);
    mjModel* m = w->model();
    mjData* d = w->data();
    std::mt19937_64 rng(3);
    for (int step = 0; step < 500; ++step) {
      if (step % 50 == 0) {
        for (int a = 0; a < m->nu; ++a) {
          std::uniform_real_distribution<double> u(m->actuator_ctrlrange[2 * a],
                                                   m->actuator_ctrlrange[2 * a + 1]);
          d->ctrl[a] = u(rng);
        }
      }
      mj_step(m, d);
    }
    for (int i = 0; i < mjNWARNING; ++i)
      EXPECT_EQ(d->warning[i].number, 0) << wp << " warning " << i;
    EXPECT_FALSE(sim::GroundTruth(w).curve_names().empty()) << wp;
  }
}

TEST(CellModel, LimitsAndZeroPoseMatchTheReference) {
  auto w = make_world();
  const mjModel* m = w->model();
  const hal::SerialChain nominal = hal::ia20_nominal();
  const double ref[7][2] = {{-3.1415, 3.1415}, {-1.9198, 1.9198}, {-2.9670, 2.9670},
                            {-2.2689, 2.2689}, {-3.1415, 3.1415}, {-1.9198, 1.9198},
                            {-3.1415, 3.1415}};
  const char* names[7] = {"S", "L", "E", "U", "R", "B", "T"};
  for (int j = 0; j < 7; ++j) {
    const int id = w->joint_id(names[j]);
    EXPECT_EQ(m->jnt_range[2 * id], ref[j][0]) << names[j];
    EXPECT_EQ(m->jnt_range[2 * id + 1], ref[j][1]) << names[j];
    EXPECT_EQ(nominal.joints()[j].lower_rad, ref[j][0]);
    EXPECT_EQ(nominal.joints()[j].upper_rad, ref[j][1]);
    EXPECT_EQ(nominal.joint_names()[j], names[j]);
  }
  // Zero pose: the arm points straight up; the flange 1.50 m above base_link (1.09 m above
  // the robot frame `base`, which is 0.41 m up).
  const Eigen::Isometry3d T = nominal.forward(Eigen::VectorXd::Zero(7));
  EXPECT_NEAR(T.translation().z() + hal::kIa20BaseHeight, 1.50, 1e-12);
  EXPECT_NEAR(T.translation().head<2>().norm(), 0.0, 1e-12);
  mjData* d = w->data();
  for (int j = 0; j < 7; ++j) d->qpos[m->jnt_qposadr[w->joint_id(names[j])]] = 0.0;
  mj_kinematics(m, d);
  const Eigen::Vector3d flange(d->site_xpos + 3 * w->site_id("tool0"));
  const Eigen::Vector3d base_link(d->xpos + 3 * w->body_id("base_link"));
  EXPECT_NEAR(flange.z() - base_link.z(), 1.50, 1e-9);
}

TEST(SimRobot, NominalKinematicsEqualsMujocoWithoutErrors) {
  auto w = make_world();
  sim::SimRobot robot(w, exact());
  std::mt19937_64 rng(4);
  double worst_p = 0.0, worst_r = 0.0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::VectorXd q = random_q(rng, robot.nominal(), 0.3 * (k % 5 - 2), 0.0);
    const Eigen::Isometry3d a = robot.forward_kinematics(q), b = robot.actual_flange_pose(q);
    worst_p = std::max(worst_p, hal::position_distance(a, b));
    worst_r = std::max(worst_r, hal::rotation_distance(a, b));
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
}

TEST(SimRobot, InverseKinematicsRoundTrip) {
  auto w = make_world();
  sim::SimRobot robot(w, exact());
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.1);
  int solved = 0, from_home = 0;
  const int trials = 300;
  double worst_p = 0.0, worst_r = 0.0;
  const Eigen::VectorXd home = robot.joint_state().position_rad;
  for (int k = 0; k < trials; ++k) {
    const Eigen::VectorXd q = random_q(rng, robot.nominal(), 0.0);
    const Eigen::Isometry3d T = robot.forward_kinematics(q);
    Eigen::VectorXd seed = q;
    for (int j = 0; j < 7; ++j) seed[j] += n(rng);  // a nearby seed, as along a path
    const hal::IkResult r = robot.inverse_kinematics(T, seed);
    if (r.ok) {
      ++solved;
      const Eigen::Isometry3d back = robot.forward_kinematics(r.position_rad);
      worst_p = std::max(worst_p, hal::position_distance(T, back));
      worst_r = std::max(worst_r, hal::rotation_distance(T, back));
      EXPECT_DOUBLE_EQ(r.position_rad[2], 0.0) << "E is held";
    }
    if (robot.inverse_kinematics(T, home).ok) ++from_home;
  }
  std::cout << "IK: " << solved << "/" << trials << " from a nearby seed, " << from_home << "/"
            << trials << " from home; worst round trip " << worst_p << " m, " << worst_r
            << " rad\n";
  EXPECT_GE(solved, 290);
  EXPECT_LT(worst_p, 1e-6);
  EXPECT_LT(worst_r, 1e-6);
}

TEST(SimRobot, NullSpaceOptionUsesAllSevenJoints) {
  auto w = make_world();
  sim::SimRobotSettings s = exact();
  s.null_space = true;
  sim::SimRobot robot(w, s);
  std::mt19937_64 rng(15);
  std::normal_distribution<double> n(0.0, 0.1);
  int solved = 0, e_moved = 0;
  for (int k = 0; k < 100; ++k) {
    const Eigen::VectorXd q = random_q(rng, robot.nominal(), n(rng) * 5);
    Eigen::VectorXd seed = q;
    for (int j = 0; j < 7; ++j) seed[j] += n(rng);
    const Eigen::Isometry3d T = robot.forward_kinematics(q);
    const hal::IkResult r = robot.inverse_kinematics(T, seed);
    if (!r.ok) continue;
    ++solved;
    EXPECT_LT(hal::position_distance(T, robot.forward_kinematics(r.position_rad)), 1e-6);
    if (std::abs(r.position_rad[2] - seed[2]) > 1e-6) ++e_moved;
  }
  EXPECT_GE(solved, 95);
  EXPECT_GT(e_moved, 50) << "E takes part in the solution";
}

TEST(SimRobot, UnreachableTargetsSayWhy) {
  auto w = make_world();
  sim::SimRobot robot(w, exact());
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(2.0, 0.0, 0.0);
  const hal::IkResult r = robot.inverse_kinematics(far, std::nullopt);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("beyond reach"), std::string::npos) << r.error;
  robot.connect();
  hal::ToolPoseWaypoint wp;
  wp.pose = far;
  try {
    robot.start(hal::ToolPoseTrajectory{wp});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("waypoint 0"), std::string::npos) << e.what();
  }
  robot.set_servo(false);
  EXPECT_THROW(robot.start(hal::JointTrajectory{{1.0, Eigen::VectorXd::Zero(7)}}),
               std::runtime_error);
}

TEST(SimRobot, DefaultErrorsGiveMillimetresSmoothlyVarying) {
  auto w = make_world("box_250x120", 42);
  sim::SimRobot robot(w, sim::SimRobotSettings{});
  const sim::RobotSurvey s = sim::survey_robot(robot, Eigen::Vector3d(0.4, -0.25, 0.40),
                                               Eigen::Vector3d(0.8, 0.25, 0.50), 0.01);
  std::cout << "absolute error over " << s.poses.size() << " poses: mean " << s.mean_error_m * 1e3
            << " mm, max " << s.max_error_m * 1e3 << " mm, IK success " << s.ik_success_fraction
            << ", largest neighbour difference (1 cm apart) " << s.max_neighbour_difference_m * 1e3
            << " mm\n";
  std::cout << "after the best base fit: mean " << s.mean_error_after_base_fit_m * 1e3
            << " mm, max " << s.max_error_after_base_fit_m * 1e3 << " mm\n";
  EXPECT_GT(s.ik_success_fraction, 0.9);
  EXPECT_GT(s.mean_error_m, 1e-3);
  EXPECT_LT(s.mean_error_m, 10e-3);
  EXPECT_LT(s.max_neighbour_difference_m, 0.2e-3);
  EXPECT_LT(s.mean_error_after_base_fit_m, s.mean_error_m);
}

TEST(SimRobot, ABaseFitTakesOutARigidErrorAndNothingElse) {
  // The survey's base fit is the best rigid transform of the nominal TCP onto the true one: on
  // an exact arm nothing is left before or after it; link errors are mostly a rigid shift over
  // a small volume, and what the fit leaves is the non-rigid rest.
  auto w = make_world("box_250x120", 42);
  sim::SimRobot robot(w, exact());
  const Eigen::Vector3d lo(0.5, -0.1, 0.40), hi(0.7, 0.1, 0.46);
  const sim::RobotSurvey s = sim::survey_robot(robot, lo, hi, 0.02);
  EXPECT_LT(s.max_error_m, 1e-9);
  EXPECT_LT(s.max_error_after_base_fit_m, 1e-9);
  auto w2 = make_world("box_250x120", 42);
  sim::SimRobotSettings k = exact();
  k.link_sigma_m = 1e-3;
  sim::SimRobot bent(w2, k);
  const sim::RobotSurvey b = sim::survey_robot(bent, lo, hi, 0.02);
  std::cout << "link errors 1 mm: " << b.mean_error_m * 1e3 << " mm before, "
            << b.mean_error_after_base_fit_m * 1e3 << " mm after the base fit\n";
  EXPECT_GT(b.mean_error_m, 0.5e-3);
  EXPECT_LT(b.mean_error_after_base_fit_m, 0.5 * b.mean_error_m);
  EXPECT_GT(b.max_error_after_base_fit_m, 1e-6);
}

namespace {
// Executes a MOVL of 300 mm at 50 mm/s along world y over the table, recording the true TCP
// every 4 ms while moving.
struct LineRun {
  core::Points tcp;
  Eigen::Vector3d a, b;
  double duration = 0.0;
};
LineRun run_line(sim::SimRobot& robot, sim::World& w) {
  const Eigen::Vector3d a(0.65, -0.15, 0.45), b(0.65, 0.15, 0.45);
  robot.connect();
  hal::ToolPoseWaypoint start;
  start.pose = sim::tool_down_flange_target(robot, a);
  start.motion = hal::MotionType::Joint;
  robot.move_to(start);
  hal::ToolPoseWaypoint line;
  line.pose = sim::tool_down_flange_target(robot, b);
  line.speed_m_s = 0.05;
  robot.start(hal::ToolPoseTrajectory{line});
  LineRun r{{}, a, b, robot.planned_duration()};
  const sim::GroundTruth gt(std::shared_ptr<const sim::World>(&w, [](const sim::World*) {}));
  const Eigen::Isometry3d T_world_tracker = w.T_world_tracker();
  while (!robot.motion_done()) {
    w.advance(0.004);
    r.tcp.push_back(T_world_tracker * gt.tcp().translation());
  }
  return r;
}
}  // namespace

TEST(SimRobot, LinearMoveStaysOnTheLineAndVibratesAsTheThesisMeasured) {
  // Without kinematic errors and vibration the true TCP follows the commanded line.
  {
    auto w = make_world();
    sim::SimRobot robot(w, exact());
    const LineRun r = run_line(robot, *w);
    const auto d = core::distances_to_polyline(r.tcp, {r.a, r.b});
    std::cout << "MOVL 300 mm at 50 mm/s: " << r.duration << " s planned, max distance from the "
              << "line " << d.max_m * 1e3 << " mm\n";
    EXPECT_NEAR(r.duration, 0.3 / 0.05 + 0.05 / 0.5, 0.01);
    EXPECT_LT(d.max_m, 0.5e-3);
    EXPECT_LT((r.tcp.back() - r.b).norm(), 0.1e-3);
  }
  // With the default vibration: distances to a line fitted to the recording (Table 8.1: mean
  // 0.09 mm, max 0.25–0.41 mm).
  {
    sim::SimRobotSettings s = exact();
    s.vibration_rad = sim::SimRobotSettings{}.vibration_rad;
    auto w = make_world();
    sim::SimRobot robot(w, s);
    const LineRun r = run_line(robot, *w);
    // The steady part: drop the first and last 0.3 s (acceleration).
    const core::Points mid(r.tcp.begin() + 75, r.tcp.end() - 100);
    const core::LineFit fit = core::fit_line(mid);
    const core::Points ends = {fit.project(mid.front()), fit.project(mid.back())};
    const auto d = core::distances_to_polyline(mid, ends);
    std::cout << "vibration: mean " << d.mean_m * 1e3 << " mm, max " << d.max_m * 1e3 << " mm\n";
    EXPECT_GT(d.mean_m, 0.06e-3);
    EXPECT_LT(d.mean_m, 0.12e-3);
    EXPECT_GT(d.max_m, 0.2e-3);
    EXPECT_LT(d.max_m, 0.45e-3);
  }
}

TEST(GroundTruth, TaskCurvesAreTheWorkpiecesEdges) {
  auto w = make_world();
  const sim::GroundTruth gt(w);
  const sim::TaskCurve c = gt.curve_in_workpiece("top_front_edge", 1e-3);
  EXPECT_NEAR(c.points.front().x(), -0.125, 1e-12);
  EXPECT_NEAR(c.points.back().x(), 0.125, 1e-12);
  EXPECT_NEAR(c.points.front().y(), -0.06, 1e-12);
  EXPECT_NEAR(c.points.front().z(), 0.08, 1e-12);
  EXPECT_EQ(c.points.size(), 251u);
  EXPECT_THROW(gt.curve("no_such_curve"), std::invalid_argument);
  // In the tracker frame the curve lies where the workpiece stands: its top edge is 0.30 +
  // 0.01 + 0.08 m above the floor.
  const sim::TaskCurve t = gt.curve("top_front_edge", 1e-3);
  const Eigen::Vector3d world = w->T_world_tracker() * t.points.front();
  EXPECT_NEAR(world.z(), 0.39, 1e-9);
  auto cyl = make_world("cylinder_150");
  const sim::TaskCurve e = sim::GroundTruth(cyl).curve_in_workpiece("top_edge", 1e-3);
  for (const auto& p : e.points) EXPECT_NEAR(p.head<2>().norm(), 0.075, 1e-12);
  auto wave = make_world("freeform_wave");
  const sim::TaskCurve f = sim::GroundTruth(wave).curve_in_workpiece("front_top_edge", 1e-3);
  for (std::size_t i = 0; i < f.points.size(); i += 37) {
    const double x = f.points[i].x();
    EXPECT_NEAR(f.points[i].z(), 0.06 + 0.015 * std::sin(2 * M_PI * x / 0.16), 2e-5);
    EXPECT_NEAR(f.points[i].y(), -0.05, 1e-6);
    EXPECT_GT(f.normals[i].z(), 0.5);
  }
  // The normals are the smooth wave's (turned between the vertices' ones), not the 2.5 mm
  // facets' (which step by up to 3.3°): within 0.1° of the analytic normal everywhere.
  double worst = 0.0;
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    const double x = f.points[i].x(), k = 2 * M_PI / 0.16;
    const Eigen::Vector3d n = Eigen::Vector3d(-0.015 * k * std::cos(k * x), 0, 1).normalized();
    worst = std::max(worst, std::acos(std::min(1.0, n.dot(f.normals[i]))) * 180.0 / M_PI);
  }
  EXPECT_LT(worst, 0.1);
}

namespace {
// The height where a ray straight down at (x, y) of the workpiece frame first meets the
// workpiece body's geoms (NaN: it misses them).
double height_at(const sim::World& w, double x, double y) {
  const mjModel* m = w.model();
  const Eigen::Isometry3d T = w.body_pose(w.body_id("workpiece"));
  const Eigen::Vector3d from = T * Eigen::Vector3d(x, y, 0.5), dir = T.linear() * -Eigen::Vector3d::UnitZ();
  int geom = -1;
  const mjtNum d = mj_ray(m, w.data(), from.data(), dir.data(), nullptr, 1, -1, &geom);
  if (d < 0 || m->geom_bodyid[geom] != w.body_id("workpiece")) return std::nan("");
  return 0.5 - d;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

// A workpiece file brings its own mesh and its tasks as data: the wedge's sloped top and the L's
// open inside corner are in the scene exactly as the file draws them, and its task curves are
// the polylines it lists, with their normals.
TEST(GroundTruth, AWorkpieceFileBringsItsMeshAndItsTasks) {
  auto wedge = make_world("wedge_200x120");
  EXPECT_NEAR(height_at(*wedge, -0.09, 0.0), 0.04 + 0.3 * 0.01, 1e-6);  // top z = 0.04 + 0.3 (x + 0.1)
  EXPECT_NEAR(height_at(*wedge, 0.05, 0.03), 0.04 + 0.3 * 0.15, 1e-6);
  const sim::TaskCurve e = sim::GroundTruth(wedge).curve_in_workpiece("top_front_edge", 1e-3);
  EXPECT_FALSE(e.closed);
  EXPECT_NEAR((e.points.back() - e.points.front()).norm(), std::hypot(0.2, 0.06), 1e-9);
  for (std::size_t i = 0; i < e.points.size(); i += 20) {
    EXPECT_NEAR(e.points[i].z(), 0.04 + 0.3 * (e.points[i].x() + 0.1), 1e-9);
    EXPECT_NEAR(e.normals[i].dot(Eigen::Vector3d(-0.3, 0, 1).normalized()), 1.0, 1e-9);
  }
  auto l = make_world("l_part_200x160");
  EXPECT_NEAR(height_at(*l, -0.06, 0.05), 0.06, 1e-6);  // on the left arm
  EXPECT_NEAR(height_at(*l, 0.06, -0.05), 0.06, 1e-6);  // on the front arm
  EXPECT_TRUE(std::isnan(height_at(*l, 0.05, 0.05)));    // the open corner: no part there
  const sim::GroundTruth gl(l);
  const sim::TaskCurve c = gl.curve_in_workpiece("inner_corner", 1e-3);
  EXPECT_NEAR(c.points.front().x(), 0.1, 1e-12);
  EXPECT_NEAR(c.points.back().y(), 0.08, 1e-12);
  EXPECT_EQ(c.points.size(), 221u);  // 130 + 90 mm at 1 mm
  EXPECT_TRUE(gl.curve_in_workpiece("top_outline", 1e-3).closed);
  const auto names = gl.curve_names();
  EXPECT_EQ(names, (std::vector<std::string>{"inner_corner", "top_front_edge", "top_outline"}));
  // A mesh from a file, named relative to the workpiece file: a binary STL tetrahedron with
  // its corner at the origin and 0.1 m legs (80-byte header, a count, 50 bytes a triangle).
  std::filesystem::create_directories(::testing::TempDir() + "meshes");
  {
    std::ofstream stl(::testing::TempDir() + "meshes/tet.stl", std::ios::binary);
    const float v[4][3] = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}, {0, 0, 0.1f}};
    const int tri[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    const std::string header(80, ' ');
    stl.write(header.data(), 80);
    const std::uint32_t n = 4;
    stl.write(reinterpret_cast<const char*>(&n), 4);
    for (const auto& t : tri) {
      const float normal[3] = {0, 0, 0};
      stl.write(reinterpret_cast<const char*>(normal), 12);
      for (int k : t) stl.write(reinterpret_cast<const char*>(v[k]), 12);
      const std::uint16_t attr = 0;
      stl.write(reinterpret_cast<const char*>(&attr), 2);
    }
  }
  sim::CellConfig tc;
  tc.model = kModels + "/cell.xml";
  tc.workpiece = write_temp("wp_tet.xml",
                            "<mujoco><asset><mesh name='tet' file='meshes/tet.stl'/></asset>"
                            "<custom><text name='task:edge' data='0 0 0 0 0 1 0.1 0 0 0 0 1'/></custom>"
                            "<worldbody><geom type='mesh' mesh='tet' contype='0' conaffinity='0'/>"
                            "</worldbody></mujoco>");
  tc.task = "edge";
  EXPECT_NEAR(height_at(*sim::make_world(tc, 1), 0.02, 0.02), 0.06, 1e-6);
}

// A workpiece file that is not one, or a task that is not a polyline, is refused naming the
// file and what was expected.
TEST(GroundTruth, ABadWorkpieceFileIsNamed) {
  auto load = [](const std::string& file) {
    sim::CellConfig c;
    c.model = kModels + "/cell.xml";
    c.workpiece = file;
    return sim::make_world(c, 1);
  };
  auto message = [&](const std::string& file) {
    try {
      auto w = load(file);
      sim::GroundTruth(w).curve_names();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string opt = write_temp("wp_option.xml", "<mujoco><option timestep='0.01'/><worldbody>"
                                                      "<geom type='box' size='.1 .1 .1'/></worldbody></mujoco>");
  EXPECT_NE(message(opt).find(opt + ": <option> is not part of a workpiece file"), std::string::npos)
      << message(opt);
  const std::string few = write_temp(
      "wp_few.xml", "<mujoco><custom><text name='task:edge' data='0 0 0.1 0 0 1 0.1 0'/></custom>"
                    "<worldbody><geom type='box' size='.1 .1 .1'/></worldbody></mujoco>");
  EXPECT_NE(message(few).find("text 'task:edge': expected a name and x y z nx ny nz"), std::string::npos)
      << message(few);
  const std::string word = write_temp(
      "wp_word.xml", "<mujoco><custom><text name='task:edge' data='0 0 0.1 0 0 1 0.1 0 0.1 0 0 up'/>"
                     "</custom><worldbody><geom type='box' size='.1 .1 .1'/></worldbody></mujoco>");
  EXPECT_NE(message(word).find("'up' is not a number"), std::string::npos) << message(word);
  const std::string mixed = write_temp("wp_mixed.xml", "<mujoco><geom type='box' size='.1 .1 .1'/>"
                                                       "<worldbody/></mujoco>");
  EXPECT_NE(message(mixed).find("geoms beside <worldbody>"), std::string::npos) << message(mixed);
  const std::string broken = write_temp("wp_broken.xml", "<mujoco><worldbody>");
  EXPECT_NE(message(broken).find(broken + ": not XML"), std::string::npos) << message(broken);
}


TEST(Motion, AShortLinearMoveTimedByItsTurnKeepsItsSpeed) {
  // 1.2 mm at 15.6 mm/s with a 0.78° turn: the turn (60°/s, ramping at 240°/s²) takes a little
  // longer than the line. The controller keeps the line within its programmed speed anyway
  // (a triangular turn profile had crossed it at 21 mm/s, freeform_edge's final run).
  const hal::SerialChain chain = hal::ia20_nominal();
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(chain.dof());
  q0[1] = 0.6, q0[3] = -1.9, q0[5] = -0.5;
  const Eigen::Isometry3d T0 = chain.forward(q0);
  hal::ToolPoseWaypoint w;
  w.pose = T0;
  w.pose.translation() += Eigen::Vector3d(1.2e-3, 0.0, 0.0);
  w.pose.linear() =
      T0.linear() * Eigen::AngleAxisd(0.0137, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  w.motion = hal::MotionType::Linear;
  w.speed_m_s = 15.6e-3;
  const hal::MotionSettings ms;
  const auto q = hal::plan_tool_motion(chain, hal::IkOptions{}, q0, {w}, ms);
  double peak_v = 0.0, peak_w = 0.0;
  for (std::size_t k = 1; k < q.size(); ++k) {
    const Eigen::Isometry3d a = chain.forward(q[k - 1]), b = chain.forward(q[k]);
    peak_v = std::max(peak_v, hal::position_distance(a, b) / ms.control_period_s);
    peak_w = std::max(peak_w, hal::rotation_distance(a, b) / ms.control_period_s);
  }
  const Eigen::Isometry3d end = chain.forward(q.back());
  std::printf("short turned MOVL: %zu setpoints, peak %.2f mm/s (programmed %.2f), turn %.1f°/s\n",
              q.size(), peak_v * 1e3, w.speed_m_s * 1e3, peak_w * 180.0 / M_PI);
  EXPECT_LT(hal::position_distance(end, w.pose), 1e-6);
  EXPECT_LE(peak_v, 1.02 * w.speed_m_s);
  EXPECT_LE(peak_w, 1.02 * ms.rotation_speed_rad_s);
}

TEST(SimRobot, AStiffTransmissionSagsByTheHeldTorqueUnseenByTheEncoders) {
  // Joint stiffness k: the encoders reach their setpoint, the links behind the gears hang by
  // the torque they hold over k. The controller's belief (its encoders) and the truth differ
  // by exactly that; with rigid joints they agree.
  sim::SimRobotSettings s = exact();
  s.stiffness_nm_rad << 1e5, 1e5, 5e4, 5e4, 1e4, 1e4, 5e3;
  auto w = make_world();
  sim::SimRobot robot(w, s);
  robot.connect();
  hal::ToolPoseWaypoint p;
  p.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.7, 0.1, 0.45));
  p.motion = hal::MotionType::Joint;
  robot.move_to(p);
  const Eigen::VectorXd q_enc = robot.joint_state().position_rad;
  Eigen::VectorXd sag(7);
  const mjModel* m = w->model();
  for (int i = 0; i < 7; ++i) {
    const int dof = m->jnt_dofadr[w->joint_id(std::string(1, "SLEURBT"[i]))];
    sag[i] = w->data()->qfrc_bias[dof] / s.stiffness_nm_rad[i];
  }
  const Eigen::Isometry3d truth = w->site_pose(w->site_id("tool0"));
  const Eigen::Isometry3d belief = robot.T_world_base() * robot.flange_pose();
  const Eigen::Isometry3d sagged = robot.T_world_base() * robot.actual_flange_pose(q_enc - sag);
  std::cout << "sag: " << hal::position_distance(truth, belief) * 1e3 << " mm at the flange\n";
  EXPECT_GT(hal::position_distance(truth, belief), 0.05e-3);
  EXPECT_LT(hal::position_distance(truth, sagged), 1e-6);
}

TEST(SimRobot, PartialVelocityFeedForwardLagsBySpeedTimesTheServoTimeConstant) {
  // Feeding forward a share f of the velocity term leaves a lag of (1 - f)·kv/kp per joint:
  // 0.05–0.07 s on the main axes (models/ia20: kv/kp 1400/20000, 400/8000), so at 50 mm/s
  // and f = 0.5 the TCP runs 1.25–1.75 mm behind the lag-free run.
  auto w0 = make_world();
  sim::SimRobot r0(w0, exact());
  const LineRun ideal = run_line(r0, *w0);
  sim::SimRobotSettings s = exact();
  s.velocity_feedforward = 0.5;
  auto w1 = make_world();
  sim::SimRobot r1(w1, s);
  const LineRun lag = run_line(r1, *w1);
  const std::size_t mid = ideal.tcp.size() / 2;
  ASSERT_GT(lag.tcp.size(), mid);
  const Eigen::Vector3d dir = (ideal.b - ideal.a).normalized();
  const double behind = (ideal.tcp[mid] - lag.tcp[mid]).dot(dir);
  std::cout << "lag at 50 mm/s, f = 0.5: " << behind * 1e3 << " mm\n";
  EXPECT_GT(behind, 1.0e-3);
  EXPECT_LT(behind, 2.0e-3);
}
