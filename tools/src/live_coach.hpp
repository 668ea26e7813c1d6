// Hints while a person demonstrates: the training score's figures (training_score.hpp), said as
// they happen from each tracked tip sample, so that a trainee can mend a take before it ends.
#pragma once

#include <deque>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Geometry>

#include "training_score.hpp"

namespace tracetwin::tools {

class LiveCoach {
 public:
  explicit LiveCoach(TrainingParams params = {}) : p_(params) {}

  /// One tracked tip position (m) at time `t_s` and its place against the task (place_on_task,
  /// the task's true curve in the samples' frame); a hint when one is due: the tip farther off
  /// the task than params.deviation_hint_mm for kHoldS (once until it is back within half of
  /// that), or the tip's speed outside the advised band while on the task (above it for
  /// kHoldS, below it but moving for twice that); each kind at most every kRepeatS.
  std::optional<std::string> sample(double t_s, const Eigen::Vector3d& tip, const TaskPlace& at);

  /// How long a condition must last before it is said, and how soon it may be said again (s):
  /// a quarter second is longer than the hand's tremor (8-12 Hz, REFERENCE.md §4) and shorter
  /// than a stretch a person can still mend.
  static constexpr double kHoldS = 0.25, kRepeatS = 3.0;

 private:
  enum Kind { kOff, kFast, kSlow, kKinds };
  // True when `now` held since `since` for `hold` and the last hint of `kind` is old enough.
  bool due(Kind kind, bool now, double t, double hold);

  TrainingParams p_;
  std::deque<std::pair<double, Eigen::Vector3d>> recent_;  // the last smoothing_s of samples
  double since_[kKinds] = {-1.0, -1.0, -1.0};
  double said_[kKinds] = {-1e300, -1e300, -1e300};
  bool off_said_ = false;  // the tip has not come back since the last off-task hint
};

}  // namespace tracetwin::tools
