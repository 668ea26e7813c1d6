#include "task_reach.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <sstream>

#include "tracetwin/core/scanning.hpp"
#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "twin_operator.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

namespace {
// Each joint at least margin_rad inside its limits.
bool within_margin(const sim::SimRobot& robot, const Eigen::VectorXd& q, double margin_rad) {
  const Eigen::ArrayXd a = q.array();
  return !((a - robot.lower_limits_rad().array() < margin_rad).any() ||
           (robot.upper_limits_rad().array() - a < margin_rad).any());
}

// The first task point the arm misses and why, or empty.
std::string task_miss(const LoadedScenario& scenario, const std::shared_ptr<sim::World>& world,
                      const sim::SimRobot& robot, double spacing_m, double margin_rad) {
  const sim::TaskCurve curve = sim::GroundTruth(world).curve(scenario.cell.task, spacing_m);
  const Eigen::Isometry3d T_world_tracker = world->T_world_tracker();
  const Eigen::Isometry3d T_base_world = robot.T_world_base().inverse();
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
      if (!within_margin(robot, ik.position_rad, margin_rad)) {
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


// Which side of the task the face beyond its edge lies on (a unit vector across the path, in
// the working face), or none where the task has no edge there: a ray dropped along -normal from
// 20 mm above a point 3 mm to one side meets the working face within 5 mm of the path's height
// on the face's side and falls past it on the edge's side. A path in the middle of a face, a
// concave corner (both sides meet a face) or a thin rib (neither does) has no such side.
std::optional<Eigen::Vector3d> beyond_side(const sim::World& world, const Eigen::Vector3d& p,
                                           const Eigen::Vector3d& normal,
                                           const Eigen::Vector3d& across) {
  constexpr double kAside = 3e-3, kAbove = 20e-3, kFaceBand = 5e-3;
  auto falls_past = [&](const Eigen::Vector3d& side) {
    const double d = world.ray(p + kAside * side + kAbove * normal, -normal);
    return d < 0.0 || d > kAbove + kFaceBand;
  };
  const bool plus = falls_past(across), minus = falls_past(-across);
  if (plus == minus) return std::nullopt;
  return plus ? across : Eigen::Vector3d(-across);
}

// The scanner poses scan_view_miss tries at a point of the task, and the arm that must hold them.
struct ViewSearch {
  const sim::SimRobot& robot;
  std::vector<std::optional<Eigen::VectorXd>> seeds;  ///< IK seeds, each tried over every view
  Eigen::Isometry3d T_base_world, T_flange_camera;
  Eigen::Vector3d robot_at;  ///< the robot base in the world (the image's "down" toward it)
  double margin_rad = 0.0;

  // Whether a view sees the working face (normal `normal`) at `p` and the face beyond the edge
  // (toward `out`, `along` the path) within 70° of their normals: the camera on the axis
  // tilted 25-65° from the normal toward `out`, swung up to ±70° about the normal, 0.50-0.70 m
  // away, turned any of 8 ways about its axis (eq. 5.2's image orientation, core::scanner_target).
  bool sees(const Eigen::Vector3d& p, const Eigen::Vector3d& normal, const Eigen::Vector3d& along,
            const Eigen::Vector3d& out) const {
    constexpr double kDeg = M_PI / 180.0;
    const double min_sight = std::cos(70.0 * kDeg);
    for (const auto& seed : seeds)
      for (const double tilt : {25.0, 35.0, 45.0, 55.0, 65.0})
        for (const double swing : {0.0, 30.0, -30.0, 50.0, -50.0, 70.0, -70.0}) {
          const Eigen::Vector3d side = std::cos(swing * kDeg) * out + std::sin(swing * kDeg) * along;
          const Eigen::Vector3d axis =
              std::cos(tilt * kDeg) * normal + std::sin(tilt * kDeg) * side;  // path to camera
          if (axis.dot(out) < min_sight) continue;
          for (const double standoff : {0.55, 0.50, 0.60, 0.65, 0.70})
            for (int spin = 0; spin < 8; ++spin) {
              Eigen::Isometry3d T_world_camera = core::scanner_target(p, axis, robot_at, standoff);
              T_world_camera.linear() *=
                  Eigen::AngleAxisd(spin * 45.0 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
              const hal::IkResult ik = robot.inverse_kinematics(
                  T_base_world * T_world_camera * T_flange_camera.inverse(), seed);
              if (ik.ok && within_margin(robot, ik.position_rad, margin_rad)) return true;
            }
        }
    return false;
  }
};

// The first stretch of the task where no scanner pose the arm can hold sees the face beyond the
// edge, or empty. Every `kEvery` of arc length (and at both ends) a view is looked for that sees
// the working face and the face beyond it at most 70 deg from their normals (the Kinect's
// usable incidence, ScanParams::max_face_incidence_rad's figure; the face beyond is taken
// perpendicular to the working face, as on the boxes, wedge, L-part and cylinder), at a
// stand-off of 0.50-0.70 m (the Kinect's depth range at its best accuracy, REFERENCE.md section
// 2), turned any way about its axis, each joint `margin_rad` inside its limits. The search is
// wider than the pipeline's planner (core::reachable_scan_poses) so that a placement it rejects
// has no such view at all, and one the planner fails on stays in the family as the planner's
// miss. The flange-to-camera offset is the twin's own: this is the scenario author's check.
std::string scan_view_miss(const LoadedScenario& scenario, const std::shared_ptr<sim::World>& world,
                           const sim::SimRobot& robot, double margin_rad) {
  constexpr double kEvery = 40e-3;
  const sim::GroundTruth truth(world);
  const sim::TaskCurve curve = truth.curve(scenario.cell.task, 1e-3);
  const Eigen::Isometry3d T_world_tracker = world->T_world_tracker();
  const Eigen::Isometry3d T_base_world = robot.T_world_base().inverse();
  // The arm's present joints, then seeds spread over each joint's range (the IK is local).
  ViewSearch search{robot, {std::nullopt}, T_base_world, truth.flange().inverse() * truth.scanner(),
                    robot.T_world_base().translation(), margin_rad};
  for (const Eigen::VectorXd& q :
       core::spread_joint_seeds(robot.lower_limits_rad(), robot.upper_limits_rad(), 8))
    search.seeds.emplace_back(q);
  const std::size_t n = curve.points.size();
  std::vector<std::size_t> at;
  {
    double s = 0.0, next = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0) s += (curve.points[i] - curve.points[i - 1]).norm();
      if (s >= next - 1e-9 || i + 1 == n) at.push_back(i), next = s + kEvery;
    }
  }
  for (const std::size_t i : at) {
    const Eigen::Vector3d p = T_world_tracker * curve.points[i];
    const Eigen::Vector3d normal = (T_world_tracker.linear() * curve.normals[i]).normalized();
    const std::size_t a = i >= 5 ? i - 5 : 0, b = std::min(n - 1, i + 5);
    Eigen::Vector3d t = T_world_tracker.linear() * (curve.points[b] - curve.points[a]);
    t = (t - t.dot(normal) * normal).normalized();
    const std::optional<Eigen::Vector3d> out = beyond_side(*world, p, normal, normal.cross(t));
    if (!out) continue;
    if (!search.sees(p, normal, t, *out)) {
      std::ostringstream m;
      m << "the face beyond the edge at task point " << i << " (" << 1e3 * p.x() << ", "
        << 1e3 * p.y() << ", " << 1e3 * p.z()
        << " mm in the world) is seen from no scanner pose the arm holds";
      return m.str();
    }
  }
  return "";
}
}  // namespace

PlacementProblem placement_problem(const LoadedScenario& scenario, double spacing_m,
                                   double margin_rad, bool scan_views) {
  using Kind = PlacementProblem::Kind;
  auto world = sim::make_world(scenario.cell, scenario.scenario.seed);
  sim::SimRobot robot(world, sim::SimRobotSettings{});
  if (std::string miss = task_miss(scenario, world, robot, spacing_m, margin_rad); !miss.empty())
    return {Kind::task_reach, miss};
  if (scan_views)
    if (std::string miss = scan_view_miss(scenario, world, robot, margin_rad); !miss.empty())
      return {Kind::scan_view, miss};
  robot.connect();
  robot.set_servo(true);
  try {
    for (int k = 0; k < scenario.setup.tool_poses; ++k)
      twin_operator::tool_tip_in_cone(robot, *world, k, scenario.setup.tool_poses);
  } catch (const std::exception& e) {
    return {Kind::tool_calibration, std::string("the tool calibration: ") + e.what()};
  }
  return {};
}

}  // namespace tracetwin::tools
