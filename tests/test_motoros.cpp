// MotoROS simple_message: the codec, and the robot driver against the emulated controller
// (the simulated IA20 behind the controller's rules) over loopback TCP (REFERENCE.md §7).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "emulators.hpp"
#include "sim_fixtures.hpp"
#include "tracetwin/drivers/motoros.hpp"
#include "tracetwin/sim/devices.hpp"

using namespace tracetwin;
using namespace tracetwin::drivers;
namespace sm = tracetwin::drivers::simple_message;

TEST(SimpleMessage, BodySizesMatchTheController) {
  EXPECT_EQ(sm::encode(sm::RobotStatus{}).body.size(), 28u);
  EXPECT_EQ(sm::encode(sm::JointTrajPtFull{}).body.size(), 136u);
  EXPECT_EQ(sm::encode(sm::JointFeedback{}).body.size(), 132u);
  EXPECT_EQ(sm::encode(sm::MotionCtrl{}).body.size(), 52u);
  EXPECT_EQ(sm::encode(sm::MotionReply{}).body.size(), 60u);
  sm::JointTrajPtFull p;
  p.sequence = 3;
  p.time = 1.5f;
  p.pos[6] = -0.25f;
  const auto bytes = sm::frame(sm::encode(p));
  ASSERT_EQ(bytes.size(), 4u + 12u + 136u);
  std::int32_t len = 0, type = 0;
  std::memcpy(&len, bytes.data(), 4);
  std::memcpy(&type, bytes.data() + 4, 4);
  EXPECT_EQ(len, 148);
  EXPECT_EQ(type, 14);
  std::vector<std::uint8_t> buf(bytes.begin(), bytes.begin() + 100);
  EXPECT_FALSE(sm::take_message(buf).has_value());  // incomplete: wait for more
  buf.assign(bytes.begin(), bytes.end());
  const auto m = sm::take_message(buf);
  ASSERT_TRUE(m.has_value());
  EXPECT_TRUE(buf.empty());
  const sm::JointTrajPtFull q = sm::decode_traj_point(*m);
  EXPECT_EQ(q.sequence, 3);
  EXPECT_EQ(q.time, 1.5f);
  EXPECT_EQ(q.pos[6], -0.25f);
  EXPECT_THROW(sm::decode_reply(*m), sm::DecodeError);
  std::vector<std::uint8_t> bad = {0, 0, 0, 0x7f, 1, 2, 3};  // a length of ~2^31
  EXPECT_THROW(sm::take_message(bad), sm::DecodeError);
  const std::string d = sm::describe(sm::kInvalid, sm::kInvalidDataStartPos);
  EXPECT_NE(d.find("3011"), std::string::npos);
  EXPECT_NE(d.find("not the current position"), std::string::npos);
  EXPECT_NE(sm::describe(sm::kNotReady, sm::kNotReadyServoOff).find("servos are off"),
            std::string::npos);
}

namespace {
const std::string kModels = std::string(TRACETWIN_SOURCE_DIR) + "/models";

// The emulated controller on free ports, stepped by a thread at about four times real time.
struct Controller {
  std::shared_ptr<sim::World> world;
  std::unique_ptr<sim::SimRobot> robot;
  std::unique_ptr<tools::MotoRosEmulator> emulator;
  std::atomic<bool> stop{false};
  std::thread thread;

  /// advance = false: the emulator answers but its robot never moves (a stuck controller).
  explicit Controller(tools::MotoRosEmulatorSettings s = {}, bool advance = true) {
    sim::CellConfig c;
    c.model = kModels + "/cell.xml";
    c.workpiece = kModels + "/workpieces/box_250x120.xml";
    c.task = "top_front_edge";
    world = sim::make_world(c, 1);
    robot = std::make_unique<sim::SimRobot>(world, tracetwin::testing::exact_robot());
    s.motion_port = 0;
    s.state_port = 0;
    emulator = std::make_unique<tools::MotoRosEmulator>(world, *robot, s);
    thread = std::thread([this, advance] {
      const auto t0 = std::chrono::steady_clock::now();
      const double sim0 = world->time();
      while (!stop) {
        if (advance)
          world->advance(0.002);
        else
          std::this_thread::sleep_for(std::chrono::microseconds(500));
        emulator->step();
        std::this_thread::sleep_until(
            t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>((world->time() - sim0) / 4.0)));
      }
    });
  }
  void halt() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  ~Controller() { halt(); }
  MotoRosSettings client() const {
    MotoRosSettings m;
    m.motion_port = emulator->motion_port();
    m.state_port = emulator->state_port();
    return m;
  }
};
}  // namespace

TEST(MotoRosDriver, JointAndCartesianMovesArrive) {
  Controller c;
  MotoRosRobot r(c.client());
  r.connect();
  EXPECT_TRUE(r.servo_on());
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  Eigen::VectorXd q1 = q0;
  q1[0] += 0.1;
  q1[3] -= 0.05;
  r.start(hal::JointTrajectory{{0.0, q0}, {0.6, q0 + 0.5 * (q1 - q0)}, {1.2, q1}});
  r.wait_motion_done();
  EXPECT_LT((r.joint_state().position_rad - q1).cwiseAbs().maxCoeff(), 2e-4);
  // A 60 mm MOVL planned here and streamed as joint points.
  Eigen::Isometry3d target = r.flange_pose();
  target.translation() += Eigen::Vector3d(0.03, -0.04, 0.03);
  hal::ToolPoseWaypoint w;
  w.pose = target;
  w.speed_m_s = 0.1;
  r.move_to(w);
  EXPECT_LT((r.flange_pose().translation() - target.translation()).norm(), 2e-4);
  r.disconnect();
}

TEST(MotoRosDriver, ABusyQueueIsRetried) {
  tools::MotoRosEmulatorSettings s;
  s.queue_size = 2;
  Controller c(s);
  MotoRosRobot r(c.client());
  r.connect();
  Eigen::Isometry3d target = r.flange_pose();
  target.translation() += Eigen::Vector3d(0.0, 0.05, 0.0);
  hal::ToolPoseWaypoint w;
  w.pose = target;
  w.speed_m_s = 0.1;
  r.move_to(w);
  EXPECT_LT((r.flange_pose().translation() - target.translation()).norm(), 2e-4);
  EXPECT_GT(r.busy_retries(), 0u);
  c.halt();
  EXPECT_EQ(c.emulator->busy_replies, r.busy_retries());
}

// What waiting for the motion threw ("" when it finished).
std::string motion_error(MotoRosRobot& r) {
  try {
    r.wait_motion_done();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(MotoRosDriver, AQueueThatNeverDrainsIsAnErrorAtItsDeadline) {
  // The controller's robot never moves: its one-point queue stays full and every further point
  // is answered BUSY. The driver gives up timeout_s after the point is due, names the
  // deadline, and stops the robot (before the fix it resent forever).
  tools::MotoRosEmulatorSettings s;
  s.queue_size = 1;
  Controller c(s, /*advance=*/false);
  MotoRosSettings m = c.client();
  m.timeout_s = 0.3;
  MotoRosRobot r(m);
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  Eigen::VectorXd q1 = q0;
  q1[0] += 0.02;
  r.start(hal::JointTrajectory{{0.0, q0}, {0.1, q0 + 0.5 * (q1 - q0)}, {0.2, q1}});
  const std::string error = motion_error(r);
  EXPECT_NE(error.find("BUSY"), std::string::npos) << error;
  EXPECT_NE(error.find("timeout_s"), std::string::npos) << error;
  EXPECT_GT(r.busy_retries(), 0u);
}

TEST(MotoRosDriver, ANaNPointIsRefusedAndTheControllerGoesOn) {
  // A NaN joint passes comparisons against the limits (both are false): the controller must
  // refuse it as an invalid position, and answer the next trajectory as usual.
  Controller c;
  MotoRosRobot r(c.client());
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  Eigen::VectorXd bad = q0;
  bad[1] = std::nan("");
  r.start(hal::JointTrajectory{{0.0, q0}, {0.5, bad}});
  const std::string error = motion_error(r);
  EXPECT_NE(error.find("refused"), std::string::npos) << error;
  EXPECT_EQ(c.emulator->last_refusal_subcode, sm::kInvalidDataPosition);
  Eigen::VectorXd q1 = q0;
  q1[0] += 0.05;
  r.start(hal::JointTrajectory{{0.0, q0}, {0.6, q1}});
  r.wait_motion_done();
  EXPECT_LT((r.joint_state().position_rad - q1).cwiseAbs().maxCoeff(), 2e-4);
}

TEST(MotoRosDriver, ABadFirstPointIsRefusedWithTheControllersSubcode) {
  Controller c;
  MotoRosRobot r(c.client());
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  Eigen::VectorXd off = q0;
  off[1] += 0.05;
  try {
    r.start(hal::JointTrajectory{{0.0, off}, {1.0, q0}});
    ADD_FAILURE() << "a first point 50 mrad away from the robot was accepted";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("point 0 refused"), std::string::npos) << m;
    EXPECT_NE(m.find("3011"), std::string::npos) << m;
    EXPECT_NE(m.find("INVALID_DATA_START_POS"), std::string::npos) << m;
  }
  // The controller is still usable afterwards.
  Eigen::VectorXd q1 = q0;
  q1[5] += 0.05;
  r.start(hal::JointTrajectory{{0.0, q0}, {0.5, q1}});
  r.wait_motion_done();
  EXPECT_LT((r.joint_state().position_rad - q1).cwiseAbs().maxCoeff(), 2e-4);
}

TEST(MotoRosDriver, ServosOffIsNotReady) {
  Controller c;
  MotoRosRobot r(c.client());
  r.connect();
  r.set_servo(false);
  EXPECT_FALSE(r.servo_on());
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  try {
    r.start(hal::JointTrajectory{{0.0, q0}, {1.0, q0}});
    ADD_FAILURE() << "moved with the servos off";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("5006"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CHECK_MOTION_READY"), std::string::npos) << e.what();
  }
  r.set_servo(true);
  EXPECT_TRUE(r.servo_on());
}

TEST(MotoRosDriver, ADroppedConnectionMidTrajectoryIsAClearErrorAndTheRobotStops) {
  tools::MotoRosEmulatorSettings s;
  s.drop_after_points = 12;  // of a 3 s move streamed every 40 ms (76 points)
  Controller c(s);
  MotoRosRobot r(c.client());
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  Eigen::VectorXd q1 = q0;
  q1[0] += 0.3;
  hal::JointTrajectory t;
  for (int k = 0; k <= 75; ++k) t.push_back({0.04 * k, q0 + (q1 - q0) * (k / 75.0)});
  r.start(t);
  try {
    r.wait_motion_done();
    ADD_FAILURE() << "the trajectory finished although the controller dropped the connection";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("dropped mid-trajectory"), std::string::npos) << e.what();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // > 1 s simulated
  c.halt();
  EXPECT_EQ(c.emulator->drops, 1u);
  EXPECT_EQ(c.emulator->last_drop, "test hook");
  EXPECT_DOUBLE_EQ(c.robot->stream_time_left(), 0.0);
  const double s_joint = c.robot->joint_state().position_rad[0];
  EXPECT_LT(s_joint, q0[0] + 0.3 * 0.5) << "the robot went on after the drop";
  EXPECT_GT(s_joint, q0[0]);
  EXPECT_TRUE(c.robot->motion_done());
}

namespace {
// A joint move of `seconds` on joint S by `rad`, 40 ms between points.
hal::JointTrajectory short_move(const Eigen::VectorXd& q0, double rad, double seconds) {
  hal::JointTrajectory t;
  const int n = static_cast<int>(seconds / 0.04);
  for (int k = 0; k <= n; ++k) {
    Eigen::VectorXd q = q0;
    q[0] += rad * k / n;
    t.push_back({0.04 * k, q});
  }
  return t;
}
// True when the emulator closes `s` within `seconds` (it reads the end of the stream).
bool closed_within(TcpStream& s, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (s.readable(0.05) && !s.receive_some()) return true;
  }
  return false;
}
}  // namespace

TEST(MotoRosEmulator, ASecondMotionClientIsRefusedWhileOneDrives) {
  // As MotoROS (MAX_MOTION_CONNECTIONS 1): the newcomer is closed, the running client drives on.
  Controller c;
  MotoRosRobot r(c.client());
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  r.start(short_move(q0, 0.1, 1.0));
  auto second = TcpStream::connect("127.0.0.1", c.emulator->motion_port(), 1.0);
  EXPECT_TRUE(closed_within(second, 2.0)) << "the second motion client was kept";
  r.wait_motion_done();
  EXPECT_NEAR(r.joint_state().position_rad[0], q0[0] + 0.1, 2e-3);
  c.halt();
  EXPECT_EQ(c.emulator->drops, 0u);
  EXPECT_GE(c.emulator->connections_refused, 1u);
}

TEST(MotoRosEmulator, AHundredConnectionsAtOnceLeaveItServing) {
  // 100 clients on each port: four state clients are kept and one motion client, the rest
  // closed at once (no descriptor held); once they leave, a driver connects and moves.
  Controller c;
  std::vector<TcpStream> storm;
  for (int k = 0; k < 100; ++k) {
    storm.push_back(TcpStream::connect("127.0.0.1", c.emulator->state_port(), 2.0));
    storm.push_back(TcpStream::connect("127.0.0.1", c.emulator->motion_port(), 2.0));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LE(c.emulator->state_clients(), 4u);
  EXPECT_GE(c.emulator->connections_refused, 195u);
  storm.clear();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  MotoRosRobot r(c.client());
  r.connect();
  const Eigen::VectorXd q0 = r.joint_state().position_rad;
  r.start(short_move(q0, -0.05, 0.5));
  r.wait_motion_done();
  EXPECT_NEAR(r.joint_state().position_rad[0], q0[0] - 0.05, 2e-3);
}

TEST(MotoRosEmulator, AStateClientThatNeverReadsDoesNotSlowTheOthers) {
  // One client never reads; small socket buffers fill within seconds. The one that reads gets
  // every 20 ms state throughout (a waiting send once held every client 0.25 s per tick), and
  // the silent one is dropped once 8 kB of state wait for it.
  tools::MotoRosEmulatorSettings s;
  s.state_send_buffer_bytes = 4096;
  s.max_state_backlog_bytes = 8 * 1024;
  Controller c(s);
  auto silent = TcpStream::connect("127.0.0.1", c.emulator->state_port(), 1.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto reader = TcpStream::connect("127.0.0.1", c.emulator->state_port(), 1.0);
  std::vector<std::uint8_t> inbox;
  std::vector<double> times;
  const double t_end = c.world->time() + 40.0;  // simulated
  while (c.world->time() < t_end) {
    if (!reader.readable(0.5)) break;
    const auto got = reader.receive_some();
    if (!got) break;
    inbox.insert(inbox.end(), got->begin(), got->end());
    while (auto m = simple_message::take_message(inbox))
      if (m->header.msg_type == simple_message::kJointFeedback)
        times.push_back(simple_message::decode_feedback(*m).time);
  }
  c.halt();
  ASSERT_GT(times.size(), 100u);
  double gap = 0.0;
  for (std::size_t k = 1; k < times.size(); ++k) gap = std::max(gap, times[k] - times[k - 1]);
  EXPECT_LE(gap, 0.05) << "the reading client waited " << gap << " s (simulated) for its state";
  EXPECT_GE(times.back() - times.front(), 30.0);
  EXPECT_EQ(c.emulator->state_clients_dropped, 1u);
  EXPECT_EQ(c.emulator->state_clients(), 1u);
}
