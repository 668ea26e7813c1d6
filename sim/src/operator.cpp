#include "tracetwin/sim/operator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace tracetwin::sim {

OperatorSettings load_operator_settings(hal::ConfigSection s) {
  OperatorSettings o;
  auto mm = [&](const char* k, double def_m, double lo, double hi) {
    return 1e-3 * s.number(k, 1e3 * def_m, lo, hi);
  };
  auto deg = [&](const char* k, double def_rad, double lo, double hi) {
    return M_PI / 180.0 * s.number(k, 180.0 / M_PI * def_rad, lo, hi);
  };
  o.speed_m_s = mm("speed_mm_s", o.speed_m_s, 1.0, 1000.0);
  o.corner_speed_fraction = s.number("corner_speed_fraction", o.corner_speed_fraction, 0.05, 1.0);
  o.lateral_rms_m = mm("lateral_rms_mm", o.lateral_rms_m, 0.0, 50.0);
  o.lateral_tau_s = s.number("lateral_tau_s", o.lateral_tau_s, 0.01, 100.0);
  o.lift_rms_m = mm("lift_rms_mm", o.lift_rms_m, 0.0, 50.0);
  o.tremor_rms_m = mm("tremor_rms_mm", o.tremor_rms_m, 0.0, 10.0);
  o.drift_m = mm("drift_mm", o.drift_m, 0.0, 100.0);
  o.tilt_rad = deg("tilt_deg", o.tilt_rad, 0.0, 60.0);
  o.tilt_drift_rad = deg("tilt_drift_deg", o.tilt_drift_rad, 0.0, 30.0);
  o.slip_rate_hz = s.number("slip_rate_hz", o.slip_rate_hz, 0.0, 10.0);
  o.slip_max_m = mm("slip_max_mm", o.slip_max_m, 2.0, 50.0);
  o.pause_rate_hz = s.number("pause_rate_hz", o.pause_rate_hz, 0.0, 10.0);
  o.overshoot_m = mm("overshoot_mm", o.overshoot_m, 0.0, 50.0);
  o.settle_s = s.number("settle_s", o.settle_s, 0.0, 10.0);
  o.mistake_m = mm("mistake_mm", o.mistake_m, 0.0, 100.0);
  o.mistake_length_m = mm("mistake_length_mm", o.mistake_length_m, 1.0, 1000.0);
  o.mistake_at = s.number("mistake_at", o.mistake_at, 0.0, 1.0);
  s.finish();
  return o;
}

Operator::Operator(std::shared_ptr<World> world, const OperatorSettings& settings)
    : world_(std::move(world)), settings_(settings) {
  pen_body_ = world_->body_id("pen");
  const int tip = world_->site_id("pen_tip");
  const mjModel* m = world_->model();
  if (m->site_bodyid[tip] != pen_body_) throw std::invalid_argument("pen_tip is not on the pen");
  tip_offset_ =
      Eigen::Vector3d(m->site_pos[3 * tip], m->site_pos[3 * tip + 1], m->site_pos[3 * tip + 2]);
  rng_ = world_->rng("operator");
  world_->add_hook([this, alive = alive_](World& w) {
    if (*alive) hook(w);
  });
}

namespace {
// The pen frame for a tip at p with its axis (tip → top) along z, turned so its x axis lies
// along `along` projected off the axis.
Eigen::Isometry3d pen_pose(const Eigen::Vector3d& tip, const Eigen::Vector3d& axis,
                           const Eigen::Vector3d& along, const Eigen::Vector3d& tip_offset) {
  const Eigen::Vector3d z = axis.normalized();
  Eigen::Vector3d x = along - along.dot(z) * z;
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << x, z.cross(x), z;
  T.translation() = tip - T.linear() * tip_offset;
  return T;
}
}  // namespace

namespace {
// The task curve in the world frame, walked by arc length.
struct CurveWalk {
  CurveWalk(const TaskCurve& curve_tracker, const Eigen::Isometry3d& T_wt) {
    for (std::size_t i = 0; i < curve_tracker.points.size(); ++i) {
      P.push_back(T_wt * curve_tracker.points[i]);
      N.push_back((T_wt.linear() * curve_tracker.normals[i]).normalized());
    }
    s.assign(P.size(), 0.0);
    for (std::size_t i = 1; i < P.size(); ++i) s[i] = s[i - 1] + (P[i] - P[i - 1]).norm();
    L = s.back();
  }
  // The point, direction and normal at arc length si (clamped to the curve).
  void at(double si, Eigen::Vector3d& p, Eigen::Vector3d& t, Eigen::Vector3d& nn) const {
    const std::size_t n = P.size();
    si = std::clamp(si, 0.0, L);
    const std::size_t k = std::min<std::size_t>(
        n - 2, static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), si) - s.begin()) - 1);
    const double seg = std::max(1e-12, s[k + 1] - s[k]), a = (si - s[k]) / seg;
    p = P[k] + a * (P[k + 1] - P[k]);
    t = (P[k + 1] - P[k]).normalized();
    nn = ((1 - a) * N[k] + a * N[k + 1]).normalized();
  }
  std::vector<Eigen::Vector3d> P, N;
  std::vector<double> s;
  double L = 0.0;
};

// Sharp corners: where the direction turns by more than 30° within ±5 mm; at each, the
// direction the hand comes in from.
void sharp_corners(const CurveWalk& w, std::vector<double>& corners,
                   std::vector<Eigen::Vector3d>& corner_in) {
  for (double si = 5e-3; si < w.L - 5e-3; si += 1e-3) {
    Eigen::Vector3d p0, p1, p2, t, nn;
    w.at(si - 5e-3, p0, t, nn);
    w.at(si, p1, t, nn);
    w.at(si + 5e-3, p2, t, nn);
    const double turn =
        std::acos(std::clamp((p1 - p0).normalized().dot((p2 - p1).normalized()), -1.0, 1.0));
    if (turn > M_PI / 6 && (corners.empty() || si - corners.back() > 10e-3)) {
      corners.push_back(si);
      corner_in.push_back((p1 - p0).normalized());
    }
  }
}

// The demonstrating hand along the curve (REFERENCE.md §4): its pace (slower near sharp
// corners, pauses), its lateral error (an Ornstein–Uhlenbeck wander, tremor, a slow drift,
// slips), its lift off the surface and its overshoot past corners. Every draw comes from the
// operator's stream in the order the steps ask for them.
class Hand {
 public:
  Hand(const OperatorSettings& o, double dt, std::mt19937_64& rng)
      : o_(o),
        dt_(dt),
        rng_(rng),
        rho_(std::exp(-dt / o.lateral_tau_s)),
        q_(std::sqrt(1 - rho_ * rho_)) {
    // Tremor: three sinusoids in 8–12 Hz per direction.
    for (auto& r : tf_)
      for (double& f : r) f = 8.0 + 4.0 * u_(rng_);
    for (auto& r : tp_)
      for (double& p : r) p = 2 * M_PI * u_(rng_);
    drift_sign_ = u_(rng_) < 0.5 ? -1.0 : 1.0;
    ou_b_ = o.lateral_rms_m * g_(rng_);
    ou_n_ = g_(rng_);
  }

  // The pace at arc length si and time t: held still at the start, slower near sharp corners,
  // zero while a pause lasts; pause and slip events drawn per step.
  double speed(double si, double t, double L, const std::vector<double>& corners) {
    if (!(t >= o_.settle_s && si < L)) return 0.0;
    moving = true;
    double dmin = 1e9;
    for (double c : corners) dmin = std::min(dmin, std::abs(si - c));
    const double x = std::clamp(dmin / 20e-3, 0.0, 1.0), smooth = x * x * (3 - 2 * x);
    double v = o_.speed_m_s * (o_.corner_speed_fraction + (1 - o_.corner_speed_fraction) * smooth);
    if (pause_left_ > 0.0) {
      v = 0.0;
      pause_left_ -= dt_;
    } else if (u_(rng_) < o_.pause_rate_hz * dt_) {
      pause_left_ = 0.3 + 0.7 * u_(rng_);
    }
    if (slip_t_ < 0.0 && u_(rng_) < o_.slip_rate_hz * dt_) {
      slip_t_ = 0.0;
      slip_len_ = 0.2 + 0.4 * u_(rng_);
      slip_mag_ = (u_(rng_) < 0.5 ? -1 : 1) * (2e-3 + (o_.slip_max_m - 2e-3) * u_(rng_));
    }
    return v;
  }

  // The pen tip at the curve point p (direction tan, normal nn), arc length si, time t.
  Eigen::Vector3d tip(const Eigen::Vector3d& p, const Eigen::Vector3d& tan,
                      const Eigen::Vector3d& nn, double si, double t, double L,
                      const std::vector<double>& corners,
                      const std::vector<Eigen::Vector3d>& corner_in) {
    const Eigen::Vector3d b = nn.cross(tan).normalized();
    ou_b_ = rho_ * ou_b_ + q_ * o_.lateral_rms_m * g_(rng_);
    ou_n_ = rho_ * ou_n_ + q_ * g_(rng_);
    double tremor_b = 0.0, tremor_n = 0.0;
    for (int k = 0; k < 3; ++k) {
      tremor_b += std::sin(2 * M_PI * tf_[0][k] * t + tp_[0][k]);
      tremor_n += std::sin(2 * M_PI * tf_[1][k] * t + tp_[1][k]);
    }
    const double tr = o_.tremor_rms_m / std::sqrt(1.5);
    double lateral = ou_b_ + tr * tremor_b + drift_sign_ * o_.drift_m * std::min(1.0, t / 30.0);
    if (slip_t_ >= 0.0) {
      lateral += slip_mag_ * std::pow(std::sin(M_PI * slip_t_ / slip_len_), 2);
      slip_t_ += dt_;
      if (slip_t_ > slip_len_) slip_t_ = -1.0;
    }
    // Pressed on the surface: the normal error only lifts the tip.
    double lift = std::max(0.0, o_.lift_rms_m * std::abs(ou_n_) + tr * tremor_n);
    if (o_.mistake_m > 0.0) {  // the user's mistake: a bump off the surface
      const double x = (si - o_.mistake_at * L) / o_.mistake_length_m;
      if (std::abs(x) < 0.5) lift += o_.mistake_m * std::pow(std::cos(M_PI * x), 2);
    }
    Eigen::Vector3d tip = p + lateral * b + lift * nn;
    // Overshoot past a sharp corner, decaying over 5 mm.
    for (std::size_t c = 0; c < corners.size(); ++c) {
      const double d = si - corners[c];
      if (d > 0 && d < 20e-3) tip += o_.overshoot_m * std::exp(-d / 5e-3) * corner_in[c];
    }
    return tip;
  }

  bool moving = false;  // the hand has left the start

 private:
  const OperatorSettings& o_;
  const double dt_;
  std::mt19937_64& rng_;
  std::normal_distribution<double> g_{0.0, 1.0};
  std::uniform_real_distribution<double> u_{0.0, 1.0};
  const double rho_, q_;
  double tf_[2][3], tp_[2][3];
  double drift_sign_ = 1.0, ou_b_ = 0.0, ou_n_ = 0.0;
  double pause_left_ = 0.0, slip_t_ = -1.0, slip_len_ = 0.0, slip_mag_ = 0.0;
};
}  // namespace

void Operator::start(const TaskCurve& curve_tracker) {
  if (curve_tracker.points.size() < 2)
    throw std::invalid_argument("operator: the task curve is empty");
  const CurveWalk walk(curve_tracker, world_->T_world_tracker());
  const double L = walk.L;
  std::vector<double> corners;
  std::vector<Eigen::Vector3d> corner_in;
  sharp_corners(walk, corners, corner_in);
  const double dt = world_->timestep();
  const OperatorSettings& o = settings_;
  Hand hand(o, dt, rng_);
  time_.clear();
  pose_.clear();
  tip_.clear();
  t0_ = world_->time();
  double si = 0.0, t = 0.0;
  while (true) {
    const double v = hand.speed(si, t, L, corners);
    Eigen::Vector3d p, tan, nn;
    walk.at(si, p, tan, nn);
    const Eigen::Vector3d tip = hand.tip(p, tan, nn, si, t, L, corners, corner_in);
    // The pen trails the motion by the tilt, drifting slowly about the path direction.
    const double drift_tilt = o.tilt_drift_rad * std::min(1.0, t / 30.0);
    const Eigen::Vector3d axis = Eigen::AngleAxisd(drift_tilt, tan) *
                                 (std::cos(o.tilt_rad) * nn - std::sin(o.tilt_rad) * tan);
    pose_.push_back(pen_pose(tip, axis, tan, tip_offset_));
    tip_.push_back(tip);
    time_.push_back(t0_ + t);
    si += v * dt;
    t += dt;
    if (hand.moving && si >= L) {  // the end reached: hold still for settle_s
      const double t_stop = t;
      while (t < t_stop + o.settle_s) {
        pose_.push_back(pose_.back());
        tip_.push_back(tip_.back());
        time_.push_back(t0_ + t);
        t += dt;
      }
      break;
    }
    if (t > 600.0) throw std::runtime_error("operator: the demonstration would take over 10 min");
  }
  t_end_ = time_.back();
}

void Operator::hold(const Eigen::Vector3d& tip, double tilt) {
  t0_ = world_->time();
  const Eigen::Vector3d axis =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
  pose_ = {pen_pose(tip, axis, Eigen::Vector3d::UnitX(), tip_offset_)};
  tip_ = {tip};
  time_ = {t0_};
  t_end_ = t0_;
  hook(*world_);
  world_->forward();
}

void Operator::pivot(const Eigen::Vector3d& tip, double seconds, double cone) {
  const double dt = world_->timestep();
  t0_ = world_->time();
  pose_.clear();
  tip_.clear();
  time_.clear();
  for (double t = 0.0; t <= seconds; t += dt) {
    const double ph = 2.0 * M_PI * 2.0 * t / seconds;  // two turns
    const double c = cone * (0.6 + 0.4 * std::sin(0.5 * ph));
    const Eigen::Vector3d axis(std::sin(c) * std::cos(ph), std::sin(c) * std::sin(ph), std::cos(c));
    pose_.push_back(pen_pose(tip, axis, Eigen::Vector3d::UnitX(), tip_offset_));
    tip_.push_back(tip);
    time_.push_back(t0_ + t);
  }
  t_end_ = time_.back();
}

bool Operator::done() const {
  return world_->time() >= t_end_;
}

void Operator::hook(World& w) {
  if (pose_.empty()) return;
  const double dt = w.timestep();
  const auto k = static_cast<std::size_t>(
      std::clamp((w.time() - t0_) / dt, 0.0, static_cast<double>(pose_.size() - 1)));
  const Eigen::Isometry3d& T = pose_[std::min(k, pose_.size() - 1)];
  mjData* d = w.data();
  const int mocap = w.model()->body_mocapid[pen_body_];
  const Eigen::Quaterniond q(T.linear());
  for (int i = 0; i < 3; ++i) d->mocap_pos[3 * mocap + i] = T.translation()[i];
  d->mocap_quat[4 * mocap] = q.w();
  d->mocap_quat[4 * mocap + 1] = q.x();
  d->mocap_quat[4 * mocap + 2] = q.y();
  d->mocap_quat[4 * mocap + 3] = q.z();
}

}  // namespace tracetwin::sim
