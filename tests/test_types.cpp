#include <gtest/gtest.h>

#include <random>

#include "tracetwin/hal/tracker.hpp"
#include "tracetwin/hal/types.hpp"

using namespace tracetwin::hal;

TEST(CameraIntrinsics, ProjectUnprojectRoundTrip) {
  CameraIntrinsics k;
  const Eigen::Vector3d p = k.unproject(100.0, 400.0, 1.25);
  const Eigen::Vector2d uv = k.project(p);
  EXPECT_NEAR(uv.x(), 100.0, 1e-12);
  EXPECT_NEAR(uv.y(), 400.0, 1e-12);
  EXPECT_DOUBLE_EQ(p.z(), 1.25);
  // The principal point maps to the optical axis.
  EXPECT_EQ(k.unproject(k.cx, k.cy, 2.0), Eigen::Vector3d(0, 0, 2.0));
}

TEST(DepthFrame, DerivesMillimetresAndPointsFromValidPixelsOnly) {
  DepthFrame f;
  f.intrinsics.width = 4;
  f.intrinsics.height = 2;
  f.intrinsics.cx = 1.5;
  f.intrinsics.cy = 0.5;
  f.depth_m = {1.0f, 1.2345f, 0.f, 2.f, 0.7f, 0.7f, 0.7f, 0.7f};
  f.valid = {1, 1, 0, 1, 1, 1, 0, 0};
  f.derive_from_depth_m();
  EXPECT_EQ(f.depth_mm[0], 1000);
  EXPECT_EQ(f.depth_mm[1], 1235);
  EXPECT_EQ(f.depth_mm[2], 0);
  EXPECT_EQ(f.points.size(), 5u);
  EXPECT_EQ(f.point_pixel[2], 3);
  EXPECT_NEAR(f.points[2].x(), (3 - 1.5) * 2.0 / 580.0, 1e-12);
  DepthFrame bad;
  bad.intrinsics.width = 2;
  bad.intrinsics.height = 2;
  bad.depth_m = {1.f};
  EXPECT_THROW(bad.derive_from_depth_m(), std::invalid_argument);
}

TEST(TrackerFrame, BodyLookupNamesMissingBody) {
  TrackerFrame f;
  f.bodies.push_back(RigidBodySample{.id = 3, .name = "tool"});
  EXPECT_EQ(f.body("tool").id, 3);
  try {
    f.body("pen");
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("'pen'"), std::string::npos);
  }
}

namespace {
// A tracker whose body stands still at 1 m: σ 0.02 mm noise and, every eighth frame, a
// reflection taken for a marker: the fit 1.5 mm off with three times the marker error.
class GhostedTracker final : public Tracker {
 public:
  std::vector<std::string> body_names() const override { return {"b"}; }
  double rate_hz() const override { return 120.0; }
  TrackerFrame next_frame() override {
    TrackerFrame f;
    f.time_s = ++frame_ / 120.0;
    RigidBodySample s;
    s.name = "b";
    s.valid = true;
    s.time_s = f.time_s;
    std::normal_distribution<double> n(0.0, 0.02e-3);
    s.pose.translation() = Eigen::Vector3d(1.0 + n(rng_), n(rng_), n(rng_));
    s.mean_marker_error_m = 0.1e-3;
    if (frame_ % 8 == 0) {
      s.pose.translation() += Eigen::Vector3d(1.5e-3, 0.0, 0.0);
      s.mean_marker_error_m = 0.3e-3;
    }
    f.bodies.push_back(s);
    return f;
  }

 private:
  int frame_ = 0;
  std::mt19937_64 rng_{3};
};
}  // namespace

TEST(TrackerMeasure, FramesAReflectionPulledOffAreLeftOut) {
  GhostedTracker t;
  const RigidBodySample s = t.measure("b", 0.2);  // 24 frames, 3 of them ghosted
  ASSERT_TRUE(s.valid);
  // The plain mean would sit 1.5 mm × 3/24 = 0.19 mm off; the held body's noise averages to
  // 0.02 / √21 mm.
  EXPECT_LT((s.pose.translation() - Eigen::Vector3d(1.0, 0.0, 0.0)).norm(), 0.02e-3);
  EXPECT_NEAR(s.mean_marker_error_m, 0.1e-3, 1e-9);
  EXPECT_THROW(t.measure("nobody", 0.2), std::invalid_argument);
}
