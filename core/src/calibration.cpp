#include "tracetwin/core/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Dense>

#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core {

PivotCalibration pivot_calibrate(const std::vector<hal::RigidBodySample>& samples) {
  std::vector<const hal::RigidBodySample*> v;
  for (const auto& s : samples)
    if (s.valid) v.push_back(&s);
  if (v.size() < 10) {
    throw StageError("pivot calibration",
                     "needs at least 10 valid pen samples, got " + std::to_string(v.size()));
  }
  double spread = 0.0;
  for (const auto* s : v)
    spread = std::max(
        spread, Eigen::AngleAxisd(v.front()->pose.linear().transpose() * s->pose.linear()).angle());
  if (spread < 10.0 * M_PI / 180.0) {
    std::ostringstream m;
    m << "the pen turned only " << spread * 180.0 / M_PI
      << "° about its tip; pivot it by at least 10° (better 30°) in several directions";
    throw StageError("pivot calibration", m.str());
  }
  const std::size_t valid_count = v.size();
  {
    std::vector<double> e;
    for (const auto* s : v) e.push_back(s->mean_marker_error_m);
    const double lim = 3.0 * median(e);
    if (lim > 0.0) {
      std::vector<const hal::RigidBodySample*> keep;
      for (const auto* s : v)
        if (s->mean_marker_error_m <= lim) keep.push_back(s);
      if (keep.size() >= 10) v = keep;
    }
  }
  PivotCalibration c;
  auto solve = [&](const std::vector<const hal::RigidBodySample*>& use) {
    const Eigen::Index n = static_cast<Eigen::Index>(use.size());
    Eigen::MatrixXd A(3 * n, 6);
    Eigen::VectorXd b(3 * n);
    for (Eigen::Index i = 0; i < n; ++i) {
      A.block<3, 3>(3 * i, 0) = use[static_cast<std::size_t>(i)]->pose.linear();
      A.block<3, 3>(3 * i, 3) = -Eigen::Matrix3d::Identity();
      b.segment<3>(3 * i) = -use[static_cast<std::size_t>(i)]->pose.translation();
    }
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
    c.tip_offset = x.head<3>();
    c.pivot_point = x.tail<3>();
  };
  auto residual = [&](const hal::RigidBodySample* s) {
    return (s->pose * c.tip_offset - c.pivot_point).norm();
  };
  solve(v);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<double> r;
    for (const auto* s : v) r.push_back(residual(s));
    const double lim = 3.0 * median(r);
    std::vector<const hal::RigidBodySample*> keep;
    for (const auto* s : v)
      if (residual(s) <= lim) keep.push_back(s);
    if (keep.size() < 10 || keep.size() == v.size()) break;
    v = keep;
    solve(v);
  }
  c.samples = v.size();
  c.rejected = valid_count - v.size();
  double ss = 0.0;
  for (const auto* s : v) {
    const double r = residual(s);
    ss += r * r;
    c.max_residual_m = std::max(c.max_residual_m, r);
  }
  c.rms_residual_m = std::sqrt(ss / static_cast<double>(v.size()));
  return c;
}

}  // namespace tracetwin::core
