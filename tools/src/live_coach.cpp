#include "live_coach.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace tracetwin::tools {

namespace {
std::string mm(double v, int digits) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}
}  // namespace

LiveCoach::LiveCoach(sim::TaskCurve task, TrainingParams params)
    : task_(std::move(task)), p_(params) {
  arc_.assign(task_.points.size(), 0.0);
  for (std::size_t i = 1; i < task_.points.size(); ++i)
    arc_[i] = arc_[i - 1] + (task_.points[i] - task_.points[i - 1]).norm();
}

bool LiveCoach::due(Kind kind, bool now, double t, double hold) {
  if (!now) {
    since_[kind] = -1.0;
    return false;
  }
  if (since_[kind] < 0.0) since_[kind] = t;
  if (t - since_[kind] < hold || t - said_[kind] < kRepeatS) return false;
  said_[kind] = t;
  since_[kind] = -1.0;
  return true;
}

std::optional<std::string> LiveCoach::sample(double t, const Eigen::Vector3d& tip) {
  if (task_.points.size() < 2) return std::nullopt;
  // The nearest point of the task and its place along it.
  double best = 1e300, along = 0.0;
  for (std::size_t i = 0; i + 1 < task_.points.size(); ++i) {
    const Eigen::Vector3d a = task_.points[i], d = task_.points[i + 1] - a;
    const double l2 = d.squaredNorm();
    const double u = l2 > 0.0 ? std::clamp((tip - a).dot(d) / l2, 0.0, 1.0) : 0.0;
    const double dist = (a + u * d - tip).norm();
    if (dist < best) best = dist, along = arc_[i] + u * std::sqrt(l2);
  }
  const double off_mm = best * 1e3;
  recent_.emplace_back(t, tip);
  while (recent_.size() > 2 && recent_.front().first < t - p_.smoothing_s) recent_.pop_front();
  const double dt = t - recent_.front().first;
  const double speed = dt > 0.5 * p_.smoothing_s ? (tip - recent_.front().second).norm() / dt * 1e3
                                                 : -1.0;  // mm/s; -1 until the window has filled
  const bool on_task = off_mm <= p_.on_task_mm;
  if (off_mm <= 0.5 * p_.deviation_hint_mm) off_said_ = false;
  const std::string band = mm(p_.speed_min_mm_s, 0) + "-" + mm(p_.speed_max_mm_s, 0);
  if (!off_said_ && due(kOff, on_task && off_mm > p_.deviation_hint_mm, t, kHoldS)) {
    off_said_ = true;
    return "you are " + mm(off_mm, 1) + " mm off the task at " + mm(along * 1e3, 0) +
           " mm along it: back onto it";
  }
  if (due(kFast, on_task && speed > p_.speed_max_mm_s, t, kHoldS))
    return "slow down: " + mm(speed, 0) + " mm/s against " + band + " advised";
  if (due(kSlow, on_task && speed >= p_.still_mm_s && speed < p_.speed_min_mm_s, t, 2.0 * kHoldS))
    return "a little faster: " + mm(speed, 0) + " mm/s against " + band + " advised";
  return std::nullopt;
}

}  // namespace tracetwin::tools
