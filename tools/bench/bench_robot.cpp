// The simulated robot: IK solves per second (targets 10 000/s) and simulated seconds per wall
// second while moving, without rendering (target 20x).
#include <benchmark/benchmark.h>

#include <random>

#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_robot.hpp"

using namespace tracetwin;

namespace {
std::shared_ptr<sim::World> world() {
  sim::CellConfig c;
  c.model = std::string(TRACETWIN_SOURCE_DIR) + "/models/cell.xml";
  c.workpiece = std::string(TRACETWIN_SOURCE_DIR) + "/models/workpieces/box_250x120.xml";
  c.task = "top_front_edge";
  return sim::make_world(c, 1);
}
}  // namespace

// IK from a seed 0.1 rad (per joint, random) away from the solution.
static void BM_IkSolve(benchmark::State& state) {
  auto w = world();
  sim::SimRobot robot(w, sim::SimRobotSettings{});
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 0.1);
  std::vector<std::pair<Eigen::Isometry3d, Eigen::VectorXd>> cases;
  for (int k = 0; k < 256; ++k) {
    Eigen::VectorXd q(7);
    q << n(rng) * 5, 0.4 + n(rng), 0.0, -1.2 + n(rng), n(rng) * 5, -1.0 + n(rng), n(rng) * 5;
    Eigen::VectorXd seed = q;
    for (int j = 0; j < 7; ++j) seed[j] += j == 2 ? 0.0 : n(rng);
    cases.emplace_back(robot.forward_kinematics(q), seed);
  }
  std::size_t i = 0, ok = 0;
  for (auto _ : state) {
    const auto& c = cases[i++ % cases.size()];
    ok += robot.inverse_kinematics(c.first, c.second).ok ? 1 : 0;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.counters["success"] = static_cast<double>(ok) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_IkSolve);

// One second of simulated robot motion (a MOVL at 50 mm/s) per iteration.
static void BM_RobotMotionSimSecond(benchmark::State& state) {
  auto w = world();
  sim::SimRobot robot(w, sim::SimRobotSettings{});
  robot.connect();
  hal::ToolPoseWaypoint a;
  a.pose = sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, -0.2, 0.45));
  a.motion = hal::MotionType::Joint;
  robot.move_to(a);
  bool forward = true;
  for (auto _ : state) {
    if (robot.motion_done()) {
      hal::ToolPoseWaypoint b;
      b.pose =
          sim::tool_down_flange_target(robot, Eigen::Vector3d(0.6, forward ? 0.2 : -0.2, 0.45));
      b.speed_m_s = 0.05;
      robot.start(hal::ToolPoseTrajectory{b});
      forward = !forward;
    }
    w->advance(1.0);
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RobotMotionSimSecond)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
