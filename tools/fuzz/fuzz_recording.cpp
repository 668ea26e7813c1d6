// Fuzz target for the recording reader (hal/drivers replay): a damaged, truncated, crafted or
// foreign recording must stop the replay with std::runtime_error (or hal::EndOfStream, a
// recorded end of stream), never crash, read out of bounds, allocate without bound or throw
// anything else. Seeds are recordings of a scripted session with small fake devices; the
// first byte of an input picks the device (tracker, camera, robot), the rest is its file,
// replayed with the same script. Besides the generic edits, a repair recomputes every
// block's CRC, so that mutations reach the decoding behind the checksums.
//   fuzz_recording [--iterations N] [--seed S]
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <zlib.h>

#include "fuzz_driver.hpp"
#include "tracetwin/drivers/replay.hpp"

using namespace tracetwin;
using Eigen::Isometry3d;

namespace {
std::uint64_t g_replayed = 0, g_refused = 0;

hal::RigidBodySample sample(const std::string& name, double t) {
  hal::RigidBodySample s;
  s.name = name;
  s.id = name == "pen" ? 1 : 2;
  s.time_s = t;
  s.pose.translation() = Eigen::Vector3d(0.1 * t, 0.2, 0.3);
  s.valid = true;
  s.markers_used = 4;
  return s;
}
class FakeTracker final : public hal::Tracker {
 public:
  std::vector<std::string> body_names() const override { return {"pen", "tool"}; }
  double rate_hz() const override { return 120.0; }
  hal::TrackerFrame next_frame() override {
    hal::TrackerFrame f;
    f.frame_number = ++n_;
    f.time_s = static_cast<double>(n_) / 120.0;
    f.bodies = {sample("pen", f.time_s), sample("tool", f.time_s)};
    return f;
  }
  hal::RigidBodySample measure(const std::string& body, double) override {
    return sample(body, 1.0);
  }
  void start_recording() override {}

 private:
  std::uint64_t n_ = 0;
};
class FakeCamera final : public hal::DepthCamera {
 public:
  hal::CameraIntrinsics intrinsics() const override {
    hal::CameraIntrinsics K;
    K.width = 16, K.height = 12, K.fx = K.fy = 15.0, K.cx = 7.5, K.cy = 5.5;
    return K;
  }
  hal::DepthFrame capture() override {
    hal::DepthFrame f;
    f.intrinsics = intrinsics();
    f.depth_m.assign(f.pixel_count(), 0.8f);
    f.raw.assign(f.pixel_count(), 700);
    f.valid.assign(f.pixel_count(), 1);
    f.valid[3] = 0;
    f.depth_m[3] = 0.0f;
    return f;
  }
};
class FakeRobot final : public hal::Robot {
 public:
  void connect() override {}
  void disconnect() override {}
  void set_servo(bool) override {}
  bool servo_on() const override { return true; }
  std::vector<std::string> joint_names() const override { return {"S", "L", "U"}; }
  Eigen::VectorXd lower_limits_rad() const override { return -Eigen::VectorXd::Ones(3); }
  Eigen::VectorXd upper_limits_rad() const override { return Eigen::VectorXd::Ones(3); }
  Eigen::VectorXd max_speed_rad_s() const override { return 2.0 * Eigen::VectorXd::Ones(3); }
  hal::JointState joint_state() override {
    hal::JointState s;
    s.names = joint_names();
    s.position_rad = Eigen::VectorXd::Constant(3, 0.1);
    s.velocity_rad_s = Eigen::VectorXd::Zero(3);
    return s;
  }
  Isometry3d flange_pose() override { return Isometry3d::Identity(); }
  Isometry3d forward_kinematics(const Eigen::VectorXd&) const override {
    return Isometry3d::Identity();
  }
  hal::IkResult inverse_kinematics(const Isometry3d&,
                                   const std::optional<Eigen::VectorXd>&) const override {
    return {true, Eigen::VectorXd::Zero(3), ""};
  }
  void start(const hal::ToolPoseTrajectory&) override {}
  void start(const hal::JointTrajectory&) override {}
  bool motion_done() override { return true; }
  void wait_motion_done() override {}
};

// The session every seed records and every input replays, one script per device.
void tracker_script(hal::Tracker& t, const std::function<bool()>& done) {
  t.body_names();
  for (int k = 0; k < 3; ++k) t.next_frame();
  t.measure("tool", 0.2);
  t.start_recording();
  while (done && !done()) t.next_frame();
  t.next_frame();
}
void camera_script(hal::DepthCamera& c) {
  c.intrinsics();
  c.capture();
  c.capture();
}
void robot_script(hal::Robot& r) {
  r.connect();
  if (!r.servo_on()) r.set_servo(true);
  r.set_servo(true);
  r.joint_state();
  r.flange_pose();
  r.forward_kinematics(Eigen::VectorXd::Zero(3));
  r.inverse_kinematics(Isometry3d::Identity(), std::nullopt);
  hal::ToolPoseWaypoint w;
  r.start(hal::ToolPoseTrajectory{w, w});
  r.start(hal::JointTrajectory{{0.0, Eigen::VectorXd::Zero(3)}, {0.5, Eigen::VectorXd::Ones(3)}});
  r.motion_done();
  r.wait_motion_done();
  r.disconnect();
}

std::string scratch_dir() {
  const std::filesystem::path shm("/dev/shm");
  const auto base = std::filesystem::is_directory(shm) ? shm : std::filesystem::temp_directory_path();
  const auto dir = base / ("tracetwin_fuzz_recording_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}
const std::string& scratch() {
  static const std::string dir = scratch_dir();
  return dir;
}
tracetwin::fuzz::Bytes read_file(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  const std::string b = s.str();
  return {b.begin(), b.end()};
}

std::vector<tracetwin::fuzz::Bytes> seeds() {
  const std::string d = scratch() + "/seed";
  std::filesystem::create_directories(d);
  {
    auto t = drivers::record_tracker(std::make_unique<FakeTracker>(), d + "/t.rec", "fuzz");
    int left = 3;
    tracker_script(*t, drivers::record_demonstration_done(*t, [&] { return --left < 0; }));
    auto c = drivers::record_camera(std::make_unique<FakeCamera>(), d + "/c.rec", "fuzz");
    camera_script(*c);
    auto r = drivers::record_robot(std::make_unique<FakeRobot>(), d + "/r.rec", "fuzz");
    robot_script(*r);
  }  // the recorders flush as they close
  std::vector<tracetwin::fuzz::Bytes> out;
  std::uint8_t device = 0;
  for (const char* f : {"/t.rec", "/c.rec", "/r.rec"}) {
    tracetwin::fuzz::Bytes b = read_file(d + f);
    b.insert(b.begin(), device++);
    out.push_back(std::move(b));
  }
  return out;
}

// Recomputes the CRC of every block whose length fits (format 3: magic, then blocks of kind,
// ok, u32 length, payload, u32 CRC-32 of all before it).
void repair_checksums(tracetwin::fuzz::Bytes& b) {
  std::size_t at = 1 + 8;
  while (at + 10 <= b.size()) {
    std::uint32_t n = 0;
    std::memcpy(&n, b.data() + at + 2, 4);
    if (n > b.size() - at - 10) return;
    const auto crc = static_cast<std::uint32_t>(
        crc32(crc32(0L, Z_NULL, 0), b.data() + at, static_cast<uInt>(6 + n)));
    std::memcpy(b.data() + at + 6 + n, &crc, 4);
    at += 10 + n;
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string file = scratch() + "/input.rec";
  {
    std::ofstream o(file, std::ios::binary | std::ios::trunc);
    o.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    switch (data[0] % 3) {
      case 0: {
        auto t = drivers::replay_tracker(file, "");
        tracker_script(*t, drivers::replay_demonstration_done(*t));
        drivers::check_replay_finished(*t, FakeCamera(), FakeRobot());
        break;
      }
      case 1: {
        auto c = drivers::replay_camera(file, "");
        camera_script(*c);
        break;
      }
      default: {
        auto r = drivers::replay_robot(file, "");
        robot_script(*r);
      }
    }
    ++g_replayed;
  } catch (const std::runtime_error&) {  // hal::EndOfStream is one
    ++g_refused;
  }
  return 0;
}

#ifndef TRACETWIN_LIBFUZZER
int main(int argc, char** argv) {
  const auto o = tracetwin::fuzz::parse_options(argc, argv, "fuzz_recording");
  const auto corpus = seeds();
  const int rc = tracetwin::fuzz::run("fuzz_recording", o, corpus, repair_checksums, [] {
    return std::to_string(g_replayed) + " replayed to the end, " + std::to_string(g_refused) +
           " refused";
  });
  std::filesystem::remove_all(scratch());
  return rc;
}
#endif
