#include "tracetwin/core/program.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <sstream>

#include <Eigen/Dense>

#include "tracetwin/core/errors.hpp"
#include "tracetwin/hal/rigid_fit.hpp"
#include "tracetwin/hal/rotation.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

hal::ToolPoseTrajectory RobotProgram::trajectory() const {
  hal::ToolPoseTrajectory t;
  for (const auto& p : points) {
    hal::ToolPoseWaypoint w;
    w.pose = p.flange;
    w.motion = p.motion;
    w.speed_m_s = p.speed_m_s;
    w.joint_speed_fraction = p.joint_speed_fraction;
    t.push_back(w);
  }
  return t;
}

RobotProgram make_program(const std::vector<Isometry3d>& targets, const hal::Robot& robot,
                          const ProgramParams& params) {
  if (targets.empty()) throw StageError("program", "no targets to program");
  RobotProgram prog;
  prog.joint_names = robot.joint_names();
  std::vector<std::pair<Isometry3d, hal::MotionType>> poses;
  auto along_tool = [](const Isometry3d& T, double d) {
    return Isometry3d(T * Eigen::Translation3d(0.0, 0.0, d));
  };
  if (params.approach_m > 0.0)
    poses.emplace_back(along_tool(targets.front(), -params.approach_m), hal::MotionType::Joint);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const bool first = i == 0 && params.approach_m <= 0.0;
    poses.emplace_back(targets[i], first ? hal::MotionType::Joint : hal::MotionType::Linear);
  }
  if (params.approach_m > 0.0)
    poses.emplace_back(along_tool(targets.back(), -params.approach_m), hal::MotionType::Linear);
  std::optional<Eigen::VectorXd> seed;
  std::ostringstream failures;
  int failed = 0;
  const Eigen::VectorXd lo = robot.lower_limits_rad(), hi = robot.upper_limits_rad();
  const std::size_t offset = params.approach_m > 0.0 ? 1 : 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const hal::IkResult r = robot.inverse_kinematics(poses[k].first, seed);
    std::string what = (offset && k == 0)                  ? "approach"
                       : (offset && k + 1 == poses.size()) ? "retreat"
                                                           : "target " + std::to_string(k - offset);
    if (!r.ok) {
      const Vector3d p = poses[k].first.translation() * 1e3;
      failures << "\n  " << what << " (flange at " << p.x() << ", " << p.y() << ", " << p.z()
               << " mm): " << r.error;
      ++failed;
      continue;
    }
    for (Eigen::Index j = 0; j < r.position_rad.size(); ++j) {
      if (r.position_rad[j] < lo[j] || r.position_rad[j] > hi[j]) {
        failures << "\n  " << what << ": joint " << prog.joint_names[static_cast<std::size_t>(j)]
                 << " at " << r.position_rad[j] << " rad is beyond its limits";
        ++failed;
      }
    }
    seed = r.position_rad;
    ProgramPoint pt;
    pt.flange = poses[k].first;
    pt.q = r.position_rad;
    pt.motion = poses[k].second;
    pt.speed_m_s = params.speed_m_s;
    pt.joint_speed_fraction = params.joint_speed_fraction;
    prog.points.push_back(pt);
  }
  // Joint speeds: over a short linear move the joints change about in proportion to the
  // distance, so at speed v joint j turns at |Δq_j| v / L; keep that under margin × top speed.
  const Eigen::VectorXd vmax = robot.max_speed_rad_s();
  prog.min_speed_m_s = params.speed_m_s;
  for (std::size_t k = 1; k < prog.points.size() && failed == 0; ++k) {
    ProgramPoint& pt = prog.points[k];
    if (pt.motion != hal::MotionType::Linear) continue;
    const double L = (pt.flange.translation() - prog.points[k - 1].flange.translation()).norm();
    if (L <= 0.0) continue;
    const Eigen::VectorXd dq = pt.q - prog.points[k - 1].q;
    double v = pt.speed_m_s;
    for (Eigen::Index j = 0; j < dq.size() && j < vmax.size(); ++j)
      if (std::abs(dq[j]) > 0.0)
        v = std::min(v, params.joint_speed_margin * vmax[j] * L / std::abs(dq[j]));
    if (v < pt.speed_m_s) {
      pt.speed_m_s = v;
      ++prog.slowed_points;
      prog.min_speed_m_s = std::min(prog.min_speed_m_s, v);
    }
  }
  if (failed > 0) {
    throw StageError("program",
                     std::to_string(failed) + " of " + std::to_string(poses.size()) +
                         " poses cannot be reached; nothing was moved:" + failures.str());
  }
  return prog;
}

int pace_like(RobotProgram& program, const RobotProgram& reference, int* faster) {
  if (faster) *faster = 0;
  if (program.points.size() != reference.points.size()) return 0;
  int slowed = 0;
  for (std::size_t k = 0; k < program.points.size(); ++k) {
    ProgramPoint& p = program.points[k];
    const ProgramPoint& ref = reference.points[k];
    if (p.motion != hal::MotionType::Linear || ref.motion != hal::MotionType::Linear) continue;
    if (ref.speed_m_s < p.speed_m_s) {
      p.speed_m_s = ref.speed_m_s;
      program.min_speed_m_s = std::min(program.min_speed_m_s, p.speed_m_s);
      ++slowed;
    } else if (faster && p.speed_m_s < ref.speed_m_s) {
      ++*faster;
    }
  }
  return slowed;
}

TargetTurn largest_target_turn(const std::vector<Isometry3d>& targets) {
  TargetTurn t;
  for (std::size_t i = 1; i < targets.size(); ++i) {
    const double a =
        Eigen::AngleAxisd(targets[i - 1].linear().transpose() * targets[i].linear()).angle();
    if (a > t.angle_rad) t.angle_rad = a, t.at = i - 1;
  }
  return t;
}

std::string to_jbi(const RobotProgram& p, const std::string& date) {
  std::ostringstream s;
  char buf[160];
  s << "/JOB\r\n//NAME " << p.name << "\r\n//POS\r\n///NPOS " << p.points.size()
    << ",0,0,0,0,0\r\n///TOOL 0\r\n///POSTYPE ROBOT\r\n///RECTAN\r\n///RCONF 0,0,0,0,0,0,0,0\r\n";
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const Vector3d t = p.points[i].flange.translation() * 1e3;
    const Vector3d r = hal::rotation_rpy(p.points[i].flange.linear()) * 180.0 / M_PI;
    std::snprintf(buf, sizeof(buf), "C%05zu=%.3f,%.3f,%.3f,%.4f,%.4f,%.4f\r\n", i, t.x(), t.y(),
                  t.z(), r.x(), r.y(), r.z());
    s << buf;
  }
  s << "//INST\r\n///DATE " << date << "\r\n///ATTR SC,RW\r\n///GROUP1 RB1\r\nNOP\r\n";
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    if (pt.motion == hal::MotionType::Joint) {
      std::snprintf(buf, sizeof(buf), "MOVJ C%05zu VJ=%.2f\r\n", i,
                    100.0 * pt.joint_speed_fraction);
    } else {
      std::snprintf(buf, sizeof(buf), "MOVL C%05zu V=%.1f\r\n", i, pt.speed_m_s * 1e3);  // mm/s
    }
    s << buf;
  }
  s << "END\r\n";
  return s.str();
}

std::string to_csv(const RobotProgram& p) {
  std::ostringstream s;
  s << "index,motion,speed_mm_s,x_mm,y_mm,z_mm,qw,qx,qy,qz";
  for (const auto& n : p.joint_names) s << ",q_" << n << "_rad";
  s << "\n";
  s.precision(10);
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    const Eigen::Quaterniond q(pt.flange.linear());
    const Vector3d t = pt.flange.translation() * 1e3;
    s << i << ',' << (pt.motion == hal::MotionType::Joint ? "MOVJ" : "MOVL") << ','
      << pt.speed_m_s * 1e3 << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.w() << ','
      << q.x() << ',' << q.y() << ',' << q.z();
    for (Eigen::Index j = 0; j < pt.q.size(); ++j) s << ',' << pt.q[j];
    s << "\n";
  }
  return s.str();
}

}  // namespace tracetwin::core
