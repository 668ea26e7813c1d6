// The simulated Kinect over the workpiece in the cell: one 640x480 render, and a full capture
// (camera and projector renders + the error model). Target: >= 30 captures/s.
#include <benchmark/benchmark.h>

#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/robot_survey.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"

using namespace tracetwin;

namespace {
struct Rig {
  std::shared_ptr<sim::World> world;
  std::unique_ptr<sim::SimRobot> robot;
  Rig() {
    sim::CellConfig c;
    c.model = std::string(TRACETWIN_SOURCE_DIR) + "/models/cell.xml";
    c.workpiece = std::string(TRACETWIN_SOURCE_DIR) + "/models/workpieces/box_250x120.xml";
    c.task = "top_front_edge";
    world = sim::make_world(c, 1);
    robot = std::make_unique<sim::SimRobot>(world, sim::SimRobotSettings{});
    robot->connect();
    const Eigen::Vector3d work = world->site_pose(world->site_id("work_frame")).translation();
    hal::ToolPoseWaypoint scan;
    scan.pose = sim::camera_down_flange_target(*robot, *world, "kinect_depth",
                                               work + Eigen::Vector3d(0, 0, 0.63));
    scan.motion = hal::MotionType::Joint;
    robot->move_to(scan);
  }
};
}  // namespace

static void BM_RenderOnly(benchmark::State& state) {
  Rig rig;
  sim::DepthRenderer r(rig.world->model(), 640, 480);
  const Eigen::Isometry3d T = rig.world->camera_pose(rig.world->camera_id("kinect_depth"));
  for (auto _ : state) {
    auto img = r.render_from(rig.world->data(), T, 580.0, 319.5, 239.5);
    benchmark::DoNotOptimize(img.depth_m.data());
  }
}
BENCHMARK(BM_RenderOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_KinectCapture(benchmark::State& state) {
  Rig rig;
  sim::KinectSettings s;
  s.shadow = state.range(0) != 0;
  sim::SimKinect k(rig.world, s);
  for (auto _ : state) {
    auto f = k.capture();
    benchmark::DoNotOptimize(f.points.data());
  }
  state.counters["captures_per_second"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_KinectCapture)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
