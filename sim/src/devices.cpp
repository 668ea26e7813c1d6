#include "tracetwin/sim/devices.hpp"

#include <stdexcept>

#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_robot.hpp"

namespace tracetwin::sim {

CellConfig load_cell(hal::ConfigSection cell) {
  CellConfig c;
  c.model = cell.existing_file("model", "../models/cell.xml");
  c.workpiece = cell.existing_file("workpiece", "../models/workpieces/box_250x120.xml");
  c.task = cell.text("task", "top_front_edge");
  if (cell.has("work_pose")) {
    auto p = cell.section("work_pose");
    const Eigen::Vector3d xyz = 1e-3 * p.vector3("xyz_mm", Eigen::Vector3d(650, 0, 300));
    const Eigen::Vector3d rpy = M_PI / 180.0 * p.vector3("rpy_deg", Eigen::Vector3d::Zero());
    p.finish();
    c.work_pose_set = true;
    c.T_world_work = Eigen::Translation3d(xyz) *
                     Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX());
  }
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
  return world;
}

namespace {
std::shared_ptr<World> shared_world(const hal::DeviceContext& c) {
  return c.shared.get_or_create<World>(
      "sim.world", [&] { return make_world(load_cell(c.scenario.cell), c.scenario.seed); });
}

void validate_tracker(hal::ConfigSection s, const hal::Scenario&) {
  s.number("rate_hz", 120.0, 1.0, 1000.0);  // thesis §2.1: Flex 13 at 120 FPS
  s.finish();
}

[[noreturn]] void not_built(const std::string& what, const std::string& issue) {
  throw std::runtime_error("the simulated " + what + " is not built yet (" + issue +
                           "); this scenario validates but cannot run");
}
}  // namespace

void register_devices(hal::DeviceRegistry& registry) {
  registry.add_tracker(
      "sim", {"simulated optical tracker (six cameras, MuJoCo ray casts)", validate_tracker,
              [](const hal::DeviceContext&) -> std::unique_ptr<hal::Tracker> {
                not_built("tracker", "issue 4");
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
