#include "task_reach.hpp"

#include <optional>
#include <sstream>

#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "twin_operator.hpp"

namespace tracetwin::tools {

namespace {
// The first task point the arm misses and why, or empty.
std::string task_miss(const LoadedScenario& scenario, const std::shared_ptr<sim::World>& world,
                      const sim::SimRobot& robot, double spacing_m, double margin_rad) {
  const sim::TaskCurve curve = sim::GroundTruth(world).curve(scenario.cell.task, spacing_m);
  const Eigen::Isometry3d T_world_tracker = world->T_world_tracker();
  const Eigen::Isometry3d T_base_world = robot.T_world_base().inverse();
  const Eigen::VectorXd lo = robot.lower_limits_rad(), hi = robot.upper_limits_rad();
  std::optional<Eigen::VectorXd> seed;
  const std::size_t n = curve.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = T_world_tracker * curve.points[i];
    const Eigen::Vector3d normal = T_world_tracker.linear() * curve.normals[i];
    const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < n ? i + 1 : i;
    const Eigen::Vector3d t = T_world_tracker.linear() * (curve.points[b] - curve.points[a]);
    const Eigen::Vector3d z = -normal.normalized();
    const Eigen::Vector3d x = (t - t.dot(z) * z).normalized();
    std::string why;
    bool ok = false;
    for (double sign : {1.0, -1.0}) {
      Eigen::Isometry3d T_world_tcp = Eigen::Isometry3d::Identity();
      T_world_tcp.translation() = p;
      T_world_tcp.linear().col(0) = sign * x;
      T_world_tcp.linear().col(2) = z;
      T_world_tcp.linear().col(1) = z.cross(sign * x);
      const hal::IkResult ik =
          robot.inverse_kinematics(T_base_world * T_world_tcp * robot.flange_to_tcp().inverse(), seed);
      if (!ik.ok) {
        why = ik.error;
        continue;
      }
      const Eigen::ArrayXd q = ik.position_rad.array();
      if ((q - lo.array() < margin_rad).any() || (hi.array() - q < margin_rad).any()) {
        why = "a joint within the margin of its limit";
        continue;
      }
      seed = ik.position_rad;
      ok = true;
      break;
    }
    if (!ok) {
      std::ostringstream m;
      m << "task point " << i << " (" << 1e3 * p.x() << ", " << 1e3 * p.y() << ", " << 1e3 * p.z()
        << " mm in the world): " << why;
      return m.str();
    }
  }
  return "";
}
}  // namespace

std::string placement_problem(const LoadedScenario& scenario, double spacing_m, double margin_rad) {
  auto world = sim::make_world(scenario.cell, scenario.scenario.seed);
  sim::SimRobot robot(world, sim::SimRobotSettings{});
  if (std::string miss = task_miss(scenario, world, robot, spacing_m, margin_rad); !miss.empty())
    return miss;
  robot.connect();
  robot.set_servo(true);
  try {
    for (int k = 0; k < scenario.setup.tool_poses; ++k)
      twin_operator::tool_tip_in_cone(robot, *world, k, scenario.setup.tool_poses);
  } catch (const std::exception& e) {
    return std::string("the tool calibration: ") + e.what();
  }
  return "";
}

}  // namespace tracetwin::tools
