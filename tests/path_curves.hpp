// Analytic test curves and seeded noise for the path-processing tests.
#pragma once

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::testing {

using core::Points;

/// A random rigid placement in a 1 m cube.
inline Eigen::Isometry3d random_pose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

/// Points of a planar curve c(s), s in [0, 1], sampled densely (step ≈ 0.2 mm), placed by T.
template <class F>
Points sample_curve(F c, double length_m, const Eigen::Isometry3d& T, double step_m = 0.2e-3) {
  const int n = std::max(2, static_cast<int>(std::ceil(length_m / step_m)) + 1);
  Points out;
  for (int i = 0; i < n; ++i) out.push_back(T * c(static_cast<double>(i) / (n - 1)));
  return out;
}

inline Points line(double length_m, const Eigen::Isometry3d& T) {
  return sample_curve([&](double s) { return Eigen::Vector3d(s * length_m, 0, 0); }, length_m, T);
}

inline Points arc(double radius_m, double angle_rad, const Eigen::Isometry3d& T) {
  return sample_curve(
      [&](double s) {
        const double a = s * angle_rad;
        return Eigen::Vector3d(radius_m * std::cos(a), radius_m * std::sin(a), 0);
      },
      radius_m * angle_rad, T);
}

/// Low-frequency error like a hand's (REFERENCE.md §4, thesis §8.1): per axis a sum of six
/// sinusoids in arc length with wavelengths 40–200 mm (the hand's
/// low-frequency error: τ 0.5–1 s at 40–80 mm/s) and random phases, scaled to RMS
/// sigma (smooth, as a hand with inertia is), plus white noise of `white_m`.
/// Other wavelength bands model faster hand shake.
inline Points add_hand_noise(const Points& p, double sigma_m, double white_m, std::mt19937_64& rng,
                             double min_wavelength_m = 40e-3, double max_wavelength_m = 200e-3) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> wl(min_wavelength_m, max_wavelength_m),
      ph(0.0, 2.0 * M_PI);
  constexpr int kWaves = 6;
  Eigen::Matrix<double, 3, kWaves> k, phase;
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < kWaves; ++w) k(a, w) = 2.0 * M_PI / wl(rng), phase(a, w) = ph(rng);
  const double amp = sigma_m * std::sqrt(2.0 / kWaves);  // RMS of the sum = sigma
  Points out = p;
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i > 0) s += (p[i] - p[i - 1]).norm();
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      for (int w = 0; w < kWaves; ++w) e[a] += amp * std::sin(k(a, w) * s + phase(a, w));
    out[i] = p[i] + e + white_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  return out;
}

}  // namespace tracetwin::testing
