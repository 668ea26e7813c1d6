// A person's pen and work from a real tracker in the twin's tracker frames (sim::MixedTracker):
// the twin's work placed at the real one, every real frame of a take used once, in order, a
// moved work followed, what cannot be mixed refused, a real tracker's failure never hidden.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "tracetwin/sim/devices.hpp"
#include "tracetwin/sim/mixed_tracker.hpp"
#include "tracetwin/sim/sim_tracker.hpp"

using namespace tracetwin;

namespace {
std::shared_ptr<sim::World> cell() {
  sim::CellConfig c;
  c.model = std::string(TRACETWIN_SOURCE_DIR) + "/models/cell.xml";
  c.workpiece = std::string(TRACETWIN_SOURCE_DIR) + "/models/workpieces/box_250x120.xml";
  c.task = "top_front_edge";
  return sim::make_world(c, 7);
}

// A real tracker as the driver gives it: frames at its own pace (1 ms apart here) with the pen
// moving 1 mm a frame along x from `pen0`, the work at `work` (settable while it streams). After
// start_recording, 10 frames not yet recording, then `take` frames recording.
class StreamingTracker : public hal::Tracker {
 public:
  StreamingTracker(std::vector<std::string> names, double rate_hz, Eigen::Isometry3d work)
      : names_(std::move(names)), rate_(rate_hz), work_(work) {}
  std::vector<std::string> body_names() const override { return names_; }
  double rate_hz() const override { return rate_; }
  hal::TrackerFrame next_frame() override {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const std::uint64_t k = frame_++;
    if (fail_after >= 0 && static_cast<long>(k) >= fail_after.load())
      throw std::runtime_error("no frame within 2 s");
    hal::TrackerFrame f;
    f.frame_number = k;
    f.time_s = 1000.0 + static_cast<double>(k) / rate_;
    const long since = static_cast<long>(k) - start_at_.load();
    f.recording = start_at_ >= 0 && since >= 10 && since < 10 + take;
    for (const auto& n : names_) {
      hal::RigidBodySample s;
      s.name = n;
      s.valid = true;
      s.time_s = f.time_s;
      if (n == "pen")
        s.pose.translation() = pen0 + Eigen::Vector3d(1e-3 * static_cast<double>(k), 0, 0);
      if (n == "work") {
        std::lock_guard<std::mutex> l(m_);
        s.pose = work_;
      }
      f.bodies.push_back(s);
    }
    return f;
  }
  void start_recording() override { start_at_ = static_cast<long>(frame_.load()); }
  void move_work(const Eigen::Isometry3d& T) {
    std::lock_guard<std::mutex> l(m_);
    work_ = T;
  }
  Eigen::Vector3d pen0{0.2, 0.1, 0.4};
  long take = 60;
  std::atomic<long> fail_after{-1};

 private:
  std::vector<std::string> names_;
  double rate_;
  std::mutex m_;
  Eigen::Isometry3d work_;
  std::atomic<std::uint64_t> frame_{0};
  std::atomic<long> start_at_{-1};
};

// The real work 30 mm and 20 mm from where the twin's cell puts it, turned 10° about z.
Eigen::Isometry3d real_work(const sim::World& w) {
  Eigen::Isometry3d T = w.T_world_tracker().inverse() * w.body_pose(w.body_id("work"));
  T.translation() += Eigen::Vector3d(0.03, 0.02, 0.0);
  T.linear() = Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * T.linear();
  return T;
}

// `work`: the real work's pose (before the twin's was placed at it).
std::unique_ptr<sim::MixedTracker> mixed(std::shared_ptr<sim::World> w,
                                         const Eigen::Isometry3d& work, StreamingTracker** real,
                                         std::vector<std::string> names = {"pen", "work"},
                                         double rate = 120.0) {
  auto r = std::make_unique<StreamingTracker>(std::move(names), rate, work);
  if (real) *real = r.get();
  auto twin = std::make_unique<sim::SimTracker>(w, sim::TrackerSettings{});
  return std::make_unique<sim::MixedTracker>(w, std::move(twin), std::move(r));
}

double pose_gap(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() +
         Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}
}  // namespace

TEST(MixedTracker, PlacesTheTwinsWorkAtTheRealOneAndTakesThePenFromIt) {
  auto w = cell();
  const Eigen::Isometry3d work = real_work(*w);
  const Eigen::Isometry3d want = w->T_world_tracker() * work;
  StreamingTracker* real = nullptr;
  auto t = mixed(w, work, &real);
  EXPECT_LT(pose_gap(w->body_pose(w->body_id("work")), want), 1e-9);
  EXPECT_EQ(t->placements(), 1);
  EXPECT_EQ(t->body_names(), sim::SimTracker(w, sim::TrackerSettings{}).body_names());
  const double t0 = w->time();
  for (int k = 0; k < 5; ++k) {
    const hal::TrackerFrame f = t->next_frame();
    const hal::RigidBodySample& pen = f.body("pen");
    ASSERT_TRUE(pen.valid);
    const double steps = (pen.pose.translation().x() - real->pen0.x()) / 1e-3;
    EXPECT_NEAR(steps, std::round(steps), 1e-9) << "the pen is one of the real frames' poses";
    EXPECT_LT((pen.pose.translation().tail<2>() - real->pen0.tail<2>()).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(pen.time_s, f.time_s) << "real samples on the twin's clock";
    EXPECT_LT(pose_gap(f.body("work").pose, work), 1e-12);
    EXPECT_TRUE(f.body("tool").valid) << "the twin's tracker sees its robot's tool";
    // The twin's pen is where the real one is.
    EXPECT_LT((w->body_pose(w->body_id("pen")).translation() -
               w->T_world_tracker() * pen.pose.translation())
                  .norm(),
              1e-9);
  }
  EXPECT_NEAR(w->time() - t0, 5.0 / 120.0, 1e-3) << "a twin period per frame (physics steps)";
}

TEST(MixedTracker, InsideATakeEveryRealFrameIsUsedOnceInOrder) {
  auto w = cell();
  StreamingTracker* real = nullptr;
  auto t = mixed(w, real_work(*w), &real);
  for (int k = 0; k < 20; ++k) t->next_frame();  // the twin runs ahead of the real stream
  t->start_recording();
  std::vector<double> x;
  int recorded = 0;
  bool began = false;
  for (int k = 0; k < 400; ++k) {
    const hal::TrackerFrame f = t->next_frame();
    x.push_back(f.body("pen").pose.translation().x());
    if (f.recording) began = true, ++recorded;
    if (began && !f.recording) break;
  }
  EXPECT_EQ(recorded, real->take) << "each recorded frame once";
  for (std::size_t k = 1; k < x.size(); ++k)
    ASSERT_NEAR(x[k] - x[k - 1], 1e-3, 1e-9) << "frame " << k << " lost or repeated";
}

TEST(MixedTracker, TheTwinsWorkFollowsARealWorkThatWasMoved) {
  auto w = cell();
  Eigen::Isometry3d moved = real_work(*w);
  StreamingTracker* real = nullptr;
  auto t = mixed(w, moved, &real);
  moved.translation() += Eigen::Vector3d(0.0, 0.0, 0.0002);  // 0.2 mm: noise, not a move
  real->move_work(moved);
  for (int k = 0; k < 200; ++k) t->next_frame();
  EXPECT_EQ(t->placements(), 1);
  moved.translation() += Eigen::Vector3d(0.02, 0.0, 0.0);
  real->move_work(moved);
  for (int k = 0; k < 200; ++k) t->next_frame();
  EXPECT_EQ(t->placements(), 2);
  EXPECT_LT(pose_gap(w->body_pose(w->body_id("work")), w->T_world_tracker() * moved), 1e-9);
}

TEST(MixedTracker, RefusesWhatCannotBeMixed) {
  auto w = cell();
  auto refused = [&](std::vector<std::string> names, double rate, const std::string& says) {
    try {
      mixed(w, real_work(*w), nullptr, std::move(names), rate);
      ADD_FAILURE() << "accepted; expected: " << says;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  refused({"pen"}, 120.0, "must stream the pen and the work");
  refused({"pen", "work", "tool"}, 120.0, "'tool' is on the twin's robot");
  refused({"pen", "work", "wand"}, 120.0, "'wand', a body the twin does not have");
  refused({"pen", "work"}, 100.0, "set twin.rate_hz to the real rate");
}

TEST(MixedTracker, ARealTrackerThatStopsStopsTheRun) {
  auto w = cell();
  StreamingTracker* real = nullptr;
  auto t = mixed(w, real_work(*w), &real);
  real->fail_after = 0;  // from now on no frame comes
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  try {
    for (int k = 0; k < 100; ++k) t->next_frame();
    ADD_FAILURE() << "frames went on after the real tracker failed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the real tracker: no frame within 2 s"),
              std::string::npos)
        << e.what();
  }
}
