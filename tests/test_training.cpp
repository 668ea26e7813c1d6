// The training score on takes whose figures are known by construction: a straight 100 mm task,
// a pen at 120 Hz held 20° off the normal.
#include <gtest/gtest.h>

#include <cmath>

#include "live_coach.hpp"
#include "training_score.hpp"

namespace tt = tracetwin;
using Eigen::Vector3d;

namespace {

tt::sim::TaskCurve straight_task() {
  tt::sim::TaskCurve c;
  for (int i = 0; i <= 100; ++i) {
    c.points.emplace_back(i * 1e-3, 0.0, 0.0);
    c.normals.emplace_back(0.0, 0.0, 1.0);
  }
  return c;
}

const Vector3d kTip(0.0, 0.0, -0.15);  // the tip 150 mm below the pen's body, pen frame

// Pen frames for tips along the task at `speed` m/s from x0 to x1, `lateral(x)` across it, with
// still holds of `hold` s at both ends and a pause of `pause` s at x = 50 mm.
std::vector<tt::hal::RigidBodySample> take(double x0, double x1, double speed,
                                           double (*lateral)(double), double pause = 0.0,
                                           double hold = 0.5) {
  std::vector<tt::hal::RigidBodySample> out;
  const double dt = 1.0 / 120.0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(20.0 * M_PI / 180.0, Vector3d::UnitY()).toRotationMatrix();
  double t = 0.0, x = x0;
  bool paused = false;
  double pause_left = pause;
  while (true) {
    tt::hal::RigidBodySample s;
    s.valid = true;
    s.time_s = t;
    const Vector3d tip(x, lateral(x), 0.0);
    s.pose.linear() = R;
    s.pose.translation() = tip - R * kTip;
    out.push_back(s);
    t += dt;
    if (t < hold) continue;
    if (x >= x1) {
      if (t > hold + (x1 - x0) / speed + pause + 2 * hold) break;
      continue;
    }
    if (!paused && x >= 0.05 && pause_left > 0.0) {
      pause_left -= dt;
      if (pause_left <= 0.0) paused = true;
      continue;
    }
    x = std::min(x1, x + speed * dt);
  }
  return out;
}

double none(double) { return 0.0; }
double one_mm(double) { return 1e-3; }
double bump(double x) { return (x > 0.06 && x < 0.07) ? 3e-3 : 0.0; }

}  // namespace

TEST(TrainingScore, AnExactTakeScoresItsPartsAsMeasured) {
  const auto s = tt::tools::score_demonstration(take(0.0, 0.1, 0.04, none), kTip, straight_task());
  EXPECT_NEAR(s.deviation_max_mm, 0.0, 1e-9);
  EXPECT_NEAR(s.start_gap_mm, 0.0, 1e-9);
  EXPECT_NEAR(s.end_gap_mm, 0.0, 1e-9);
  EXPECT_GT(s.coverage, 0.99);
  EXPECT_NEAR(s.speed_mean_mm_s, 40.0, 2.0);  // ramps at the smoothing window's ends
  EXPECT_NEAR(s.tilt_mean_deg, 20.0, 1e-6);
  EXPECT_NEAR(s.tilt_std_deg, 0.0, 1e-3);
  EXPECT_EQ(s.pauses, 0);
  EXPECT_TRUE(s.hints.empty()) << s.hints.front();
  EXPECT_GT(s.score, 95.0);
}

TEST(TrainingScore, EachFaultIsMeasuredAndHinted) {
  const auto task = straight_task();
  const double clean = tt::tools::score_demonstration(take(0.0, 0.1, 0.04, none), kTip, task).score;
  // 1 mm to the side all along: the deviation is 1 mm, no stretch beyond 1.5 mm is named.
  const auto side = tt::tools::score_demonstration(take(0.0, 0.1, 0.04, one_mm), kTip, task);
  EXPECT_NEAR(side.deviation_mean_mm, 1.0, 1e-6);
  EXPECT_NEAR(side.deviation_max_mm, 1.0, 1e-6);
  EXPECT_LT(side.score, clean);
  // 3 mm off between 60 and 70 mm: named, with its place.
  const auto off = tt::tools::score_demonstration(take(0.0, 0.1, 0.04, bump), kTip, task);
  EXPECT_NEAR(off.deviation_max_mm, 3.0, 1e-6);
  ASSERT_FALSE(off.hints.empty());
  EXPECT_EQ(off.hints.front(), "you left the task by 3.0 mm between 60 and 70 mm along it");
  // Started 10 mm late and stopped 5 mm short.
  const auto gaps = tt::tools::score_demonstration(take(0.01, 0.095, 0.04, none), kTip, task);
  EXPECT_NEAR(gaps.start_gap_mm, 10.0, 1e-6);
  EXPECT_NEAR(gaps.end_gap_mm, 5.0, 1e-6);
  EXPECT_LT(gaps.score, clean);
  // Too fast.
  const auto fast = tt::tools::score_demonstration(take(0.0, 0.1, 0.12, none), kTip, task);
  EXPECT_NEAR(fast.speed_mean_mm_s, 120.0, 8.0);
  bool slow_down = false;
  for (const auto& h : fast.hints) slow_down = slow_down || h.rfind("slow down: ", 0) == 0;
  EXPECT_TRUE(slow_down);
  EXPECT_LT(fast.score, clean);
  // A 1 s pause in the middle (the holds at the ends are not pauses).
  const auto paused = tt::tools::score_demonstration(take(0.0, 0.1, 0.04, none, 1.0), kTip, task);
  EXPECT_EQ(paused.pauses, 1);
  EXPECT_NEAR(paused.paused_s, 1.0, 0.25);
  EXPECT_LT(paused.score, clean);
}

TEST(TrainingScore, ATakeThatNeverReachesTheTaskIsRefused) {
  auto far = take(0.0, 0.1, 0.04, none);
  for (auto& f : far) f.pose.translation().y() += 0.05;
  EXPECT_THROW(tt::tools::score_demonstration(far, kTip, straight_task()), std::invalid_argument);
}

// While the pen traces: a 3 mm bump from 60 to 80 mm at 40 mm/s is off the task for 0.5 s and is
// said once, a quarter second in, where the pen then is (70 mm); a clean take at the same speed
// gets no hint; a take at 120 mm/s is told to slow down, one at 10 mm/s to speed up.
TEST(LiveCoach, SaysWhatTheScoreWouldWhileThePenTraces) {
  const tt::sim::TaskCurve task = straight_task();
  const std::vector<double> arc = tt::tools::task_arc_lengths(task);
  auto hints = [&](const std::vector<tt::hal::RigidBodySample>& pen) {
    tt::tools::LiveCoach coach;
    std::vector<std::string> out;
    for (const auto& s : pen) {
      const Vector3d tip = s.pose * kTip;
      if (auto h = coach.sample(s.time_s, tip, tt::tools::place_on_task(task, arc, tip)))
        out.push_back(*h);
    }
    return out;
  };
  EXPECT_TRUE(hints(take(0.0, 0.1, 0.04, none)).empty());
  const auto off =
      hints(take(0.0, 0.1, 0.04, [](double x) { return (x > 0.06 && x < 0.08) ? 3e-3 : 0.0; }));
  ASSERT_EQ(off.size(), 1u);
  EXPECT_NE(off[0].find("3.0 mm off the task at 7"), std::string::npos) << off[0];
  const auto fast = hints(take(0.0, 0.1, 0.12, none));
  ASSERT_FALSE(fast.empty());
  EXPECT_NE(fast[0].find("slow down: 120 mm/s"), std::string::npos) << fast[0];
  const auto slow = hints(take(0.0, 0.1, 0.01, none));
  ASSERT_FALSE(slow.empty());
  EXPECT_NE(slow[0].find("a little faster: 10 mm/s"), std::string::npos) << slow[0];
}
