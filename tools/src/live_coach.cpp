#include "live_coach.hpp"

#include <algorithm>
#include <cmath>

namespace tracetwin::tools {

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

std::optional<std::string> LiveCoach::sample(double t, const Eigen::Vector3d& tip,
                                             const TaskPlace& at) {
  const double off_mm = at.distance_m * 1e3, along = at.arc_m;
  recent_.emplace_back(t, tip);
  while (recent_.size() > 2 && recent_.front().first < t - p_.smoothing_s) recent_.pop_front();
  const double dt = t - recent_.front().first;
  const double speed = dt > 0.5 * p_.smoothing_s ? (tip - recent_.front().second).norm() / dt * 1e3
                                                 : -1.0;  // mm/s; -1 until the window has filled
  const bool on_task = off_mm <= p_.on_task_mm;
  if (off_mm <= 0.5 * p_.deviation_hint_mm) off_said_ = false;
  const std::string band =
      fixed_text(p_.speed_min_mm_s, 0) + "-" + fixed_text(p_.speed_max_mm_s, 0);
  if (!off_said_ && due(kOff, on_task && off_mm > p_.deviation_hint_mm, t, kHoldS)) {
    off_said_ = true;
    return "you are " + fixed_text(off_mm, 1) + " mm off the task at " +
           fixed_text(along * 1e3, 0) + " mm along it: back onto it";
  }
  if (due(kFast, on_task && speed > p_.speed_max_mm_s, t, kHoldS))
    return "slow down: " + fixed_text(speed, 0) + " mm/s against " + band + " advised";
  if (due(kSlow, on_task && speed >= p_.still_mm_s && speed < p_.speed_min_mm_s, t, 2.0 * kHoldS))
    return "a little faster: " + fixed_text(speed, 0) + " mm/s against " + band + " advised";
  return std::nullopt;
}

}  // namespace tracetwin::tools
