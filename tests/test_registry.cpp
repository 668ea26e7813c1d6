#include <gtest/gtest.h>

#include "tracetwin/hal/registry.hpp"

using namespace tracetwin::hal;

namespace {
// A tiny fake tracker: one body moving along x at 1 m/s.
class FakeTracker final : public Tracker {
 public:
  explicit FakeTracker(double rate) : rate_(rate) {}
  std::vector<std::string> body_names() const override { return {"pen"}; }
  double rate_hz() const override { return rate_; }
  TrackerFrame next_frame() override {
    TrackerFrame f;
    f.frame_number = n_++;
    f.time_s = static_cast<double>(f.frame_number) / rate_;
    RigidBodySample s;
    s.name = "pen";
    s.id = 1;
    s.time_s = f.time_s;
    s.valid = f.frame_number % 2 == 0;  // every other frame lost
    if (s.valid) s.pose.translation() = Eigen::Vector3d(f.time_s, 0, 0);
    f.bodies.push_back(s);
    return f;
  }

 private:
  double rate_;
  std::uint64_t n_ = 0;
};

Scenario scenario_with(const std::string& tracker_yaml) {
  const std::string text = "devices:\n  tracker:\n" + tracker_yaml +
                           "  camera:\n    driver: none\n  robot:\n    driver: none\n";
  auto d = std::make_shared<ConfigDiagnostics>();
  ConfigSection root = ConfigSection::load_string(text, "reg.yaml", d);
  Scenario s;
  s.file = "reg.yaml";
  s.name = "reg";
  s.root = root;
  ConfigSection devs = root.section("devices");
  s.tracker = {"tracker", "", devs.section("tracker")};
  s.tracker.driver = s.tracker.settings.text("driver", "");
  return s;
}

DeviceRegistry fake_registry() {
  DeviceRegistry r;
  r.add_tracker("fake", {"test",
                         [](ConfigSection s, const Scenario&) {
                           s.number("rate_hz", 100.0, 1.0, 1000.0);
                           s.finish();
                         },
                         [](const DeviceContext& c) -> std::unique_ptr<Tracker> {
                           auto set = c.device.settings;
                           return std::make_unique<FakeTracker>(set.number("rate_hz", 100.0));
                         }});
  return r;
}
}  // namespace

TEST(Registry, CreatesByNameAndValidatesSettings) {
  auto r = fake_registry();
  auto s = scenario_with("    driver: fake\n    rate_hz: 50\n");
  r.validate(s);
  // Only the tracker section was read into the scenario; camera and robot have no driver.
  ASSERT_EQ(s.diagnostics()->issues().size(), 0u);
  SharedResources shared;
  auto t = r.create_tracker(s, shared);
  ASSERT_NE(t, nullptr);
  EXPECT_DOUBLE_EQ(t->rate_hz(), 50.0);
}

TEST(Registry, UnknownDriverListsKnownOnes) {
  auto r = fake_registry();
  auto s = scenario_with("    driver: natnett\n");
  r.validate(s);
  ASSERT_EQ(s.diagnostics()->issues().size(), 1u);
  const auto& i = s.diagnostics()->issues()[0];
  EXPECT_EQ(i.field, "devices.tracker.driver");
  EXPECT_NE(i.message.find("'natnett'"), std::string::npos);
  EXPECT_NE(i.message.find("fake"), std::string::npos);
  SharedResources shared;
  EXPECT_THROW(r.create_tracker(s, shared), UnknownDriverError);
}

TEST(Registry, SettingTypoIsCaughtByTheDriversValidator) {
  auto r = fake_registry();
  auto s = scenario_with("    driver: fake\n    rate_hzz: 50\n");
  r.validate(s);
  ASSERT_EQ(s.diagnostics()->issues().size(), 1u);
  EXPECT_EQ(s.diagnostics()->issues()[0].field, "devices.tracker.rate_hzz");
  EXPECT_EQ(s.diagnostics()->issues()[0].line, 4);
}

TEST(Registry, SharedResourcesAreCreatedOnce) {
  SharedResources shared;
  int made = 0;
  auto a = shared.get_or_create<int>("world", [&] {
    ++made;
    return std::make_shared<int>(5);
  });
  auto b = shared.get_or_create<int>("world", [&] {
    ++made;
    return std::make_shared<int>(6);
  });
  EXPECT_EQ(made, 1);
  EXPECT_EQ(a.get(), b.get());
}

TEST(Tracker, MeasureAveragesOnlyValidSamples) {
  FakeTracker t(100.0);
  // Frames 0..9 at t = 0..0.09 s; valid at even frames: x = 0, .02, .04, .06, .08 -> mean .04.
  const RigidBodySample s = t.measure("pen", 0.1);
  EXPECT_TRUE(s.valid);
  EXPECT_NEAR(s.pose.translation().x(), 0.04, 1e-12);
  EXPECT_THROW(t.measure("nobody", 0.1), std::invalid_argument);
}
