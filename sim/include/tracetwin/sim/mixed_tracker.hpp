// A person at a real tracker in front of the twin (operator training without robot time): the
// bodies a real tracker streams (the pen in the person's hand, the work object it traces) in
// the twin's tracker frames, and the twin's work placed where the real one is, so that the
// simulated robot scans and executes on the object the person traced. The real tracker's
// global frame is taken as the twin's tracker frame (site `tracker_frame`): set Motive's ground
// plane so that the real work lies where the twin's robot reaches it.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tracetwin/hal/tracker.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct MixedTrackerSettings {
  std::string pen_body = "pen", work_body = "work";
  /// The real work body is averaged this long when the twin's is first placed (s).
  double place_measure_s = 0.5;
  /// A real work body that has stood this far (mm, deg) from where the twin's was placed for
  /// `moved_s` is taken to have been moved, and the twin's follows it: 7-70 times a static
  /// body's scatter (σ 0.007-0.07 mm, REFERENCE.md §3), half the executed-path bound.
  double moved_mm = 0.5, moved_deg = 0.3;
  double moved_s = 0.25;
};

class MixedTracker final : public hal::Tracker {
 public:
  /// Takes every body `real` streams instead of the twin's; `real` must stream the pen and the
  /// work and no body of the twin's robot (the tool, the scanner: the real tracker cannot see
  /// the simulated robot), and run at the twin's rate. Places the twin's work at the real one
  /// (blocking until the real tracker has measured it). Throws std::runtime_error naming what
  /// does not fit.
  MixedTracker(std::shared_ptr<World> world, std::unique_ptr<hal::Tracker> twin,
               std::unique_ptr<hal::Tracker> real, const MixedTrackerSettings& settings = {});
  ~MixedTracker() override;

  std::vector<std::string> body_names() const override { return twin_->body_names(); }
  double rate_hz() const override { return twin_->rate_hz(); }
  /// One twin frame (the twin's clock advances a period) with the real bodies in it. Inside a
  /// take (from start_recording until the real take has ended) each real frame is used once,
  /// in order, so the twin keeps the person's pace; outside one the newest real frame is used
  /// and the twin runs as fast as it computes. The real pen is mirrored into the twin's (the
  /// live view shows it; it shadows what it would), and the twin's work follows a real one
  /// that was moved. A real tracker's failure (its stream stopped) is thrown here.
  hal::TrackerFrame next_frame() override;
  /// The real tracking system records the take (Motive: the person stops it).
  void start_recording() override;
  void stop_recording() override { real_->stop_recording(); }

  /// How often the twin's work was placed at the real one (the first, then each move).
  int placements() const { return placements_; }

 private:
  void receive();
  hal::TrackerFrame take_real();
  void follow_work(const hal::RigidBodySample& work);
  void place_work(const Eigen::Isometry3d& T_tracker_work);

  std::shared_ptr<World> world_;
  std::unique_ptr<hal::Tracker> twin_, real_;
  MixedTrackerSettings settings_;
  std::vector<std::string> real_names_;
  int pen_ = -1, work_ = -1;  // world body ids
  Eigen::Isometry3d T_world_tracker_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d placed_ = Eigen::Isometry3d::Identity();  // T_world_work
  int placements_ = 0;
  std::vector<Eigen::Isometry3d> away_;  // real work samples apart from the placed pose

  std::mutex m_;  // guards what the receiver thread fills
  std::condition_variable arrived_;
  std::optional<hal::TrackerFrame> latest_;
  std::deque<hal::TrackerFrame> queue_;  // inside a take: every real frame, in order
  bool in_take_ = false, take_began_ = false;
  std::string error_;  // the real tracker's failure
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace tracetwin::sim
