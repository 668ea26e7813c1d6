// Poses in the calibration YAML files: {xyz_mm, quat_wxyz}. Internal to core/src.
#pragma once

#include <cmath>
#include <sstream>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/hal/config.hpp"

namespace tracetwin::core::detail {

inline void write_pose(std::ostringstream& s, const char* key, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation() * 1e3;
  s << key << ":\n  xyz_mm: [" << t.x() << ", " << t.y() << ", " << t.z() << "]\n"
    << "  quat_wxyz: [" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z() << "]\n";
}

inline Eigen::Isometry3d read_pose(hal::ConfigSection s) {
  const Eigen::Vector3d t = 1e-3 * s.vector3("xyz_mm", Eigen::Vector3d::Zero());
  const std::vector<double> q = s.numbers("quat_wxyz", {1, 0, 0, 0});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (q.size() != 4 || std::abs(Eigen::Vector4d(q[0], q[1], q[2], q[3]).norm() - 1.0) > 1e-6) {
    s.error("quat_wxyz", "expected a unit quaternion [w, x, y, z]");
  } else {
    T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
  }
  T.translation() = t;
  s.finish();
  return T;
}

}  // namespace tracetwin::core::detail
