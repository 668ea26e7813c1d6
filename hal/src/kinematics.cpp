#include "tracetwin/hal/kinematics.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

namespace tracetwin::hal {

SerialChain::SerialChain(std::vector<RevoluteJoint> joints, const Eigen::Isometry3d& T_base_root,
                         const Eigen::Isometry3d& T_last_flange)
    : joints_(std::move(joints)), T_base_root_(T_base_root), T_last_flange_(T_last_flange) {
  for (auto& j : joints_) {
    if (!(j.axis.norm() > 0.0)) throw std::invalid_argument("joint " + j.name + ": zero axis");
    j.axis.normalize();
    if (!(j.lower_rad < j.upper_rad)) {
      throw std::invalid_argument("joint " + j.name + ": lower limit must be below upper");
    }
  }
}

std::vector<std::string> SerialChain::joint_names() const {
  std::vector<std::string> n;
  for (const auto& j : joints_) n.push_back(j.name);
  return n;
}

Eigen::VectorXd SerialChain::lower() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints_[i].lower_rad;
  return v;
}
Eigen::VectorXd SerialChain::upper() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints_[i].upper_rad;
  return v;
}
Eigen::VectorXd SerialChain::max_speed() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v[i] = joints_[i].max_speed_rad_s;
  return v;
}

std::vector<Eigen::Isometry3d> SerialChain::frames(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) {
    throw std::invalid_argument("kinematics: expected " + std::to_string(dof()) +
                                " joint values, got " + std::to_string(q.size()));
  }
  std::vector<Eigen::Isometry3d> f;
  f.reserve(joints_.size() + 1);
  Eigen::Isometry3d T = T_base_root_;
  for (int i = 0; i < dof(); ++i) {
    T = T * Eigen::Translation3d(joints_[i].origin) * Eigen::AngleAxisd(q[i], joints_[i].axis);
    f.push_back(T);
  }
  f.push_back(T * T_last_flange_);
  return f;
}

Eigen::Isometry3d SerialChain::forward(const Eigen::VectorXd& q) const {
  return frames(q).back();
}

Eigen::Matrix<double, 6, Eigen::Dynamic> SerialChain::jacobian(const Eigen::VectorXd& q) const {
  const auto f = frames(q);
  const Eigen::Vector3d p = f.back().translation();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, dof());
  for (int i = 0; i < dof(); ++i) {
    const Eigen::Vector3d z = f[i].linear() * joints_[i].axis;
    J.block<3, 1>(0, i) = z.cross(p - f[i].translation());
    J.block<3, 1>(3, i) = z;
  }
  return J;
}

double SerialChain::reach_m() const {
  double r = T_last_flange_.translation().norm();
  for (int i = 1; i < dof(); ++i) r += joints_[i].origin.norm();
  return r;
}

double position_distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double rotation_distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

IkSolution SerialChain::inverse(const Eigen::Isometry3d& target, const Eigen::VectorXd& seed,
                                const IkOptions& opt) const {
  IkSolution s;
  if (seed.size() != dof()) {
    s.error =
        "seed has " + std::to_string(seed.size()) + " joints, expected " + std::to_string(dof());
    return s;
  }
  const Eigen::VectorXd lo = lower(), hi = upper();
  std::vector<int> free;
  Eigen::VectorXd q = seed;
  for (int i = 0; i < dof(); ++i) {
    bool held = false;
    for (const auto& [idx, val] : opt.held) {
      if (idx == i) {
        held = true;
        q[i] = val;
      }
    }
    if (!held) free.push_back(i);
  }
  q = q.cwiseMax(lo).cwiseMin(hi);
  const int nf = static_cast<int>(free.size());
  Eigen::Matrix<double, 6, 1> e;
  auto error_of = [&](const Eigen::Isometry3d& T) {
    e.head<3>() = target.translation() - T.translation();
    const Eigen::AngleAxisd aa(target.linear() * T.linear().transpose());
    e.tail<3>() = aa.angle() * aa.axis();
  };
  const double lambda2 = opt.damping * opt.damping;
  Eigen::MatrixXd Jf(6, nf);
  for (s.iterations = 0; s.iterations < opt.max_iterations; ++s.iterations) {
    const Eigen::Isometry3d T = forward(q);
    error_of(T);
    if (e.head<3>().norm() <= opt.position_tolerance_m &&
        e.tail<3>().norm() <= opt.rotation_tolerance_rad) {
      break;
    }
    const auto J = jacobian(q);
    for (int k = 0; k < nf; ++k) Jf.col(k) = J.col(free[k]);
    const Eigen::Matrix<double, 6, 6> A =
        Jf * Jf.transpose() + lambda2 * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = Jf.transpose() * A.ldlt().solve(e);
    // Null-space motion only while far from the target: the damped projector is not exact,
    // so the last iterations are pure task-space steps that converge to the tolerance.
    if (opt.null_space_gain > 0.0 && nf > 6 && e.norm() > 1e-4) {
      Eigen::VectorXd centre(nf);
      for (int k = 0; k < nf; ++k) centre[k] = 0.5 * (lo[free[k]] + hi[free[k]]) - q[free[k]];
      const Eigen::MatrixXd N =
          Eigen::MatrixXd::Identity(nf, nf) - Jf.transpose() * A.ldlt().solve(Jf);
      dq += opt.null_space_gain * N * centre;
    }
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > 0.5) dq *= 0.5 / step;  // keep each iteration local
    for (int k = 0; k < nf; ++k) q[free[k]] += dq[k];
    q = q.cwiseMax(lo).cwiseMin(hi);
  }
  error_of(forward(q));
  s.q = q;
  s.position_error_m = e.head<3>().norm();
  s.rotation_error_rad = e.tail<3>().norm();
  s.ok = s.position_error_m <= opt.position_tolerance_m * 10 &&
         s.rotation_error_rad <= opt.rotation_tolerance_rad * 10;
  if (s.ok) return s;
  // A joint whose range spans a full turn (the IA20's T, ±180°) that stopped at one limit may
  // reach the same pose from the other end of its range: retry once from there.
  if (!opt.wrapped) {
    for (int k : free) {
      if (hi[k] - lo[k] < 2.0 * M_PI - 1e-3) continue;
      const bool at_hi = q[k] >= hi[k] - 1e-9, at_lo = q[k] <= lo[k] + 1e-9;
      if (!at_hi && !at_lo) continue;
      Eigen::VectorXd seed2 = q;
      seed2[k] = at_hi ? q[k] - 2.0 * M_PI : q[k] + 2.0 * M_PI;
      IkOptions o2 = opt;
      o2.wrapped = true;
      IkSolution s2 = inverse(target, seed2.cwiseMax(lo).cwiseMin(hi), o2);
      if (s2.ok) return s2;
    }
  }
  // Why not: beyond reach, a joint stopped at its limit, a singularity, or no convergence.
  std::ostringstream why;
  const Eigen::Vector3d shoulder = frames(q).front().translation();
  const double dist = (target.translation() - shoulder).norm();
  if (dist > reach_m()) {
    why << "beyond reach: the flange target is " << dist << " m from the shoulder, reach "
        << reach_m() << " m";
  } else {
    std::string at_limit;
    for (int k : free) {
      if (q[k] <= lo[k] + 1e-9 || q[k] >= hi[k] - 1e-9) {
        at_limit += (at_limit.empty() ? "" : ", ") + joints_[k].name;
      }
    }
    const auto J = jacobian(q);
    for (int k = 0; k < nf; ++k) Jf.col(k) = J.col(free[k]);
    const double smin = Eigen::JacobiSVD<Eigen::MatrixXd>(Jf).singularValues().minCoeff();
    if (!at_limit.empty()) {
      why << "joint limit: " << at_limit << " stopped at its limit";
    } else if (smin < 1e-3) {
      why << "singular: smallest singular value of the Jacobian " << smin;
    } else {
      why << "did not converge";
    }
  }
  why << " (remaining error " << s.position_error_m * 1e3 << " mm, "
      << s.rotation_error_rad * 180.0 / M_PI << " deg)";
  s.error = why.str();
  return s;
}

SerialChain ia20_nominal() {
  // REFERENCE.md §1 (sia20d_macro.xacro): origin, axis, limits (floored), max speed.
  std::vector<RevoluteJoint> j = {
      {"S", {0, 0, 0.0}, {0, 0, 1}, -3.1415, 3.1415, 2.2689},
      {"L", {0, 0, 0}, {0, 1, 0}, -1.9198, 1.9198, 2.2689},
      {"E", {0, 0, 0.49}, {0, 0, 1}, -2.9670, 2.9670, 2.9670},
      {"U", {0, 0, 0}, {0, -1, 0}, -2.2689, 2.2689, 2.9670},
      {"R", {0, 0, 0.42}, {0, 0, -1}, -3.1415, 3.1415, 3.4906},
      {"B", {0, 0, 0}, {0, -1, 0}, -1.9198, 1.9198, 3.4906},
      {"T", {0, 0, 0.18}, {0, 0, -1}, -3.1415, 3.1415, 6.9813},
  };
  // In the robot frame `base` (0.41 m above base_link), S sits at the origin: its URDF origin
  // z = 0.41 above base_link is exactly the base frame's height.
  const Eigen::Isometry3d T_base_root = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_t_flange = Eigen::Isometry3d::Identity();
  T_t_flange.linear() = Eigen::AngleAxisd(-M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return SerialChain(std::move(j), T_base_root, T_t_flange);
}

}  // namespace tracetwin::hal
