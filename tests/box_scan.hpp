// A synthetic scan of the 250 x 120 x 80 mm box (bottom centre at the origin) for the cloud and
// scanning tests.
#pragma once

#include <random>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::testing {

inline const Eigen::Vector3d kBoxHalf(0.125, 0.06, 0.04);

/// The faces a scanner at `eye` sees (top, front y−, right x+), points 1.5 mm apart, Gaussian
/// noise of `sigma_m` along the line of sight, and (when `outlier_fraction` > 0) that share of
/// extra points up to 50 mm off.
inline core::Points box_scan(const Eigen::Vector3d& eye, double sigma_m, double outlier_fraction,
                             std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, sigma_m);
  std::uniform_real_distribution<double> u(-0.05, 0.05), pick(0, 1);
  core::Points pts;
  const double h = 1.5e-3, top = 2.0 * kBoxHalf.z();
  auto add = [&](const Eigen::Vector3d& p) {
    pts.push_back(p + n(rng) * (p - eye).normalized());
    if (outlier_fraction > 0.0 && pick(rng) < outlier_fraction)
      pts.push_back(p + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  };
  for (double x = -kBoxHalf.x(); x <= kBoxHalf.x(); x += h)
    for (double y = -kBoxHalf.y(); y <= kBoxHalf.y(); y += h) add(Eigen::Vector3d(x, y, top));
  for (double x = -kBoxHalf.x(); x <= kBoxHalf.x(); x += h)
    for (double z = 0; z <= top; z += h) add(Eigen::Vector3d(x, -kBoxHalf.y(), z));
  for (double y = -kBoxHalf.y(); y <= kBoxHalf.y(); y += h)
    for (double z = 0; z <= top; z += h) add(Eigen::Vector3d(kBoxHalf.x(), y, z));
  return pts;
}

}  // namespace tracetwin::testing
