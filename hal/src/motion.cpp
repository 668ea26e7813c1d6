#include "tracetwin/hal/motion.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace tracetwin::hal {

namespace {
// Normalised progress s(t) in [0, 1] of a trapezoidal profile of duration T with ramps tau.
double trapezoid(double t, double T, double tau) {
  if (t <= 0.0) return 0.0;
  if (t >= T) return 1.0;
  const double vpk = 1.0 / (T - tau);
  if (t < tau) return 0.5 * vpk * t * t / tau;
  if (t > T - tau) return 1.0 - 0.5 * vpk * (T - t) * (T - t) / tau;
  return vpk * (t - 0.5 * tau);
}
}  // namespace

std::string joint_speed_error(const SerialChain& c, const Eigen::VectorXd& dq, double dt) {
  for (int j = 0; j < c.dof(); ++j) {
    const double v = std::abs(dq[j]) / dt, vmax = c.joints()[j].max_speed_rad_s;
    if (v > vmax * (1.0 + 1e-9)) {
      std::ostringstream s;
      s << "joint " << c.joints()[j].name << " would need " << v << " rad/s, above its " << vmax
        << " rad/s";
      return s.str();
    }
  }
  return {};
}

std::vector<Eigen::VectorXd> plan_tool_motion(const SerialChain& chain, const IkOptions& ik,
                                              const Eigen::VectorXd& q0,
                                              const ToolPoseTrajectory& traj,
                                              const MotionSettings& settings) {
  const double dt = settings.control_period_s;
  std::vector<Eigen::VectorXd> out;
  Eigen::VectorXd q = q0;
  out.push_back(q);
  for (std::size_t w = 0; w < traj.size(); ++w) {
    const ToolPoseWaypoint& wp = traj[w];
    auto fail = [&](const std::string& why) {
      std::ostringstream s;
      s << "robot: waypoint " << w << " (flange at " << wp.pose.translation().transpose() * 1e3
        << " mm): " << why;
      throw std::runtime_error(s.str());
    };
    const Eigen::Isometry3d T0 = chain.forward(q);
    if (wp.motion == MotionType::Linear) {
      if (!(wp.speed_m_s > 0.0)) fail("a linear move needs a speed > 0");
      const Eigen::Vector3d p0 = T0.translation(), p1 = wp.pose.translation();
      const Eigen::Quaterniond r0(T0.linear()), r1(wp.pose.linear());
      const double L = (p1 - p0).norm(), th = r0.angularDistance(r1);
      const double v = wp.speed_m_s, a = settings.linear_accel_m_s2;
      const double w_rot = settings.rotation_speed_rad_s, a_rot = 4.0 * w_rot;
      const double TL = L >= v * v / a ? L / v + v / a : 2.0 * std::sqrt(L / a);
      const double TR =
          th >= w_rot * w_rot / a_rot ? th / w_rot + w_rot / a_rot : 2.0 * std::sqrt(th / a_rot);
      double T = std::max({TL, TR, dt});
      double tau = TL >= TR ? std::min(0.5 * T, v / a) : std::min(0.5 * T, w_rot / a_rot);
      // A move timed by its turn has the turn's profile, triangular for a small turn: the line
      // then peaks at L / (T − tau), up to 2L/T, above the programmed speed (a third above it,
      // and the wrist as much faster than planned, on a short turning move). Stretched in time
      // until neither the line nor the turn peaks above its speed.
      const double over = std::max(L / v, th / w_rot) / (T - tau);
      if (over > 1.0) T *= over, tau *= over;
      const int n = std::max(1, static_cast<int>(std::ceil(T / dt)));
      const double Tn = n * dt;
      for (int k = 1; k <= n; ++k) {
        const double s = trapezoid(k * dt, Tn, tau * Tn / T);
        Eigen::Isometry3d Tk = Eigen::Isometry3d::Identity();
        Tk.translation() = p0 + s * (p1 - p0);
        Tk.linear() = r0.slerp(s, r1).toRotationMatrix();
        const IkSolution sol = chain.inverse(Tk, q, ik);
        if (!sol.ok) fail("unreachable on the line: " + sol.error);
        const std::string sp = joint_speed_error(chain, sol.q - q, dt);
        if (!sp.empty()) fail("MOVL too fast: " + sp);
        q = sol.q;
        out.push_back(q);
      }
    } else {
      const double f = wp.joint_speed_fraction;
      if (!(f > 0.0 && f <= 1.0)) fail("joint_speed_fraction must be in (0, 1]");
      const IkSolution sol = chain.inverse(wp.pose, q, ik);
      if (!sol.ok) fail(sol.error);
      const Eigen::VectorXd dq = sol.q - q;
      double T = dt;
      for (int j = 0; j < chain.dof(); ++j)
        T = std::max(T, 0.5 * M_PI * std::abs(dq[j]) / (f * chain.joints()[j].max_speed_rad_s));
      const int n = std::max(1, static_cast<int>(std::ceil(T / dt)));
      const Eigen::VectorXd qa = q;
      for (int k = 1; k <= n; ++k) {
        const double s = 0.5 * (1.0 - std::cos(M_PI * k / n));  // cosine profile
        q = qa + s * dq;
        out.push_back(q);
      }
    }
  }
  return out;
}

}  // namespace tracetwin::hal
