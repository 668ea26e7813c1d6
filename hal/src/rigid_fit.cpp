#include "tracetwin/hal/rigid_fit.hpp"

#include <stdexcept>

#include <Eigen/Geometry>

namespace tracetwin::hal {

Eigen::Isometry3d rigid_fit(const std::vector<Eigen::Vector3d>& from,
                            const std::vector<Eigen::Vector3d>& to) {
  if (from.size() != to.size() || from.size() < 3) {
    throw std::invalid_argument("rigid_fit: needs at least 3 corresponding pairs");
  }
  // The points as the columns of 3 × n matrices, in place (a Vector3d is three packed doubles).
  const auto n = static_cast<Eigen::Index>(from.size());
  const Eigen::Map<const Eigen::Matrix3Xd> a(from.front().data(), 3, n), b(to.front().data(), 3, n);
  return Eigen::Isometry3d(Eigen::umeyama(a, b, false));
}

}  // namespace tracetwin::hal
