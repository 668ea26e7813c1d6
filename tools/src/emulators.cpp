#include "emulators.hpp"

#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <thread>

#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/operator.hpp"
#include "tracetwin/sim/sim_tracker.hpp"
#include "twin_operator.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

namespace {
// A motion client whose socket buffer stays full this long reads nothing and is dropped, so
// that it cannot hold the controller (s); the next client may then connect.
constexpr double kClientSendDeadline = 0.25;
}  // namespace

namespace sm = drivers::simple_message;

MotoRosEmulator::MotoRosEmulator(std::shared_ptr<sim::World> world, sim::SimRobot& robot,
                                 const MotoRosEmulatorSettings& settings)
    : world_(std::move(world)),
      robot_(robot),
      settings_(settings),
      motion_listener_(settings.bind, settings.motion_port),
      state_listener_(settings.bind, settings.state_port) {
  robot_.connect();
}

void MotoRosEmulator::drop_motion(const char* why) {
  last_drop = why;
  motion_.reset();
  inbox_.clear();
  traj_mode_ = false;
  queue_.clear();
  robot_.stop();  // MotoROS stops the motion when its client goes
  ++drops;
}

void MotoRosEmulator::reply(std::int32_t command, std::int32_t sequence, std::int32_t result,
                            std::int32_t subcode) {
  sm::MotionReply r;
  r.command = command;
  r.sequence = sequence;
  r.result = result;
  r.subcode = subcode;
  if (result == sm::kBusy) ++busy_replies;
  if (result != sm::kSuccess && result != sm::kBusy) {
    ++refusals;
    last_refusal_subcode = subcode;
  }
  try {
    motion_->send_all(sm::frame(sm::encode(r)), kClientSendDeadline);
  } catch (const drivers::NetError&) {  // closed, or reads nothing: the next client may come
    drop_motion("send failed");
  }
}

void MotoRosEmulator::handle(const sm::Message& m) {
  if (m.header.msg_type == sm::kMotoMotionCtrl) {
    sm::MotionCtrl c;
    try {
      c = sm::decode_ctrl(m);
    } catch (const sm::DecodeError&) {
      reply(0, 0, sm::kInvalid, sm::kInvalidMsgSize);
      return;
    }
    auto ok = [&] { reply(c.command, c.sequence, sm::kSuccess, 0); };
    if (c.group != 0) return reply(c.command, c.sequence, sm::kInvalid, sm::kInvalidGroupNo);
    switch (c.command) {
      case sm::kCheckMotionReady:
        if (!robot_.servo_on())
          return reply(c.command, c.sequence, sm::kNotReady, sm::kNotReadyServoOff);
        return ok();
      case sm::kCheckQueueCount:
        return reply(c.command, c.sequence, sm::kSuccess, static_cast<std::int32_t>(queue_.size()));
      case sm::kStopMotion:
        robot_.stop();
        queue_.clear();
        traj_mode_ = false;
        return ok();
      case sm::kStartServos:
        robot_.set_servo(true);
        return ok();
      case sm::kStopServos:
        robot_.stop();
        queue_.clear();
        traj_mode_ = false;
        robot_.set_servo(false);
        return ok();
      case sm::kResetAlarm:
        return ok();
      case sm::kStartTrajMode:
        if (!robot_.servo_on())
          return reply(c.command, c.sequence, sm::kNotReady, sm::kNotReadyServoOff);
        traj_mode_ = true;
        expected_sequence_ = 0;
        return ok();
      case sm::kStopTrajMode:
        traj_mode_ = false;
        return ok();
      case sm::kDisconnect:
        drop_motion("client disconnected");
        return;
      default:
        return reply(c.command, c.sequence, sm::kInvalid, sm::kInvalidCommand);
    }
  }
  if (m.header.msg_type == sm::kJointTrajPtFull) {
    sm::JointTrajPtFull p;
    try {
      p = sm::decode_traj_point(m);
    } catch (const sm::DecodeError&) {
      return reply(sm::kJointTrajPtFull, 0, sm::kInvalid, sm::kInvalidMsgSize);
    }
    auto refuse = [&](std::int32_t result, std::int32_t subcode) {
      reply(sm::kJointTrajPtFull, p.sequence, result, subcode);
    };
    if (!robot_.servo_on()) return refuse(sm::kNotReady, sm::kNotReadyServoOff);
    if (!traj_mode_) return refuse(sm::kNotReady, sm::kNotReadyNotStarted);
    if (p.group != 0) return refuse(sm::kInvalid, sm::kInvalidGroupNo);
    if ((p.valid_fields & 3) != 3) return refuse(sm::kInvalid, sm::kInvalidDataInsufficient);
    if (p.sequence != expected_sequence_) return refuse(sm::kInvalid, sm::kInvalidSequence);
    const double now = world_->time();
    while (!queue_.empty() && queue_.front() <= now) queue_.pop_front();
    if (queue_.size() >= settings_.queue_size) return refuse(sm::kBusy, 0);
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) q[j] = p.pos[static_cast<std::size_t>(j)];
    const Eigen::VectorXd lo = robot_.lower_limits_rad(), hi = robot_.upper_limits_rad();
    // Written so that NaN fails: a comparison with NaN is false either way.
    for (int j = 0; j < 7; ++j)
      if (!(q[j] >= lo[j] && q[j] <= hi[j])) return refuse(sm::kInvalid, sm::kInvalidDataPosition);
    if (!std::isfinite(p.time)) return refuse(sm::kInvalid, sm::kInvalidDataTime);
    if ((p.valid_fields & 4) != 0)
      for (int j = 0; j < 7; ++j)
        if (!std::isfinite(p.vel[static_cast<std::size_t>(j)]))
          return refuse(sm::kInvalid, sm::kInvalidDataSpeed);
    if (p.sequence == 0) {
      if (p.time != 0.0f) return refuse(sm::kInvalid, sm::kInvalidDataTime);
      const Eigen::VectorXd here = robot_.joint_state().position_rad;
      if ((q - here).cwiseAbs().maxCoeff() > 1e-3)
        return refuse(sm::kInvalid, sm::kInvalidDataStartPos);
    }
    try {
      robot_.stream({static_cast<double>(p.time), q});
    } catch (const std::runtime_error& e) {
      const std::string w = e.what();
      if (w.find("too fast") != std::string::npos)
        return refuse(sm::kInvalid, sm::kInvalidDataSpeed);
      if (w.find("times must increase") != std::string::npos)
        return refuse(sm::kInvalid, sm::kInvalidDataTime);
      if (w.find("current position") != std::string::npos)
        return refuse(sm::kInvalid, sm::kInvalidDataStartPos);
      return refuse(sm::kInvalid, sm::kInvalidData);
    }
    if (p.sequence > 0) queue_.push_back(now + robot_.stream_time_left());
    ++expected_sequence_;
    ++points_accepted;
    reply(sm::kJointTrajPtFull, p.sequence, sm::kSuccess, 0);
    if (settings_.drop_after_points >= 0 &&
        points_accepted >= static_cast<std::uint64_t>(settings_.drop_after_points)) {
      drop_motion("test hook");
    }
    return;
  }
  reply(m.header.msg_type, 0, sm::kInvalid, sm::kInvalidMsgType);
}

void MotoRosEmulator::send_state() {
  const bool moving = !robot_.motion_done();
  sm::RobotStatus s;
  s.drives_powered = robot_.servo_on() ? 1 : 0;
  s.e_stopped = 0;
  s.error_code = 0;
  s.in_error = 0;
  s.in_motion = moving ? 1 : 0;
  s.mode = 2;  // AUTO (play, remote)
  s.motion_possible = robot_.servo_on() ? 1 : 0;
  const hal::JointState js = robot_.joint_state();
  sm::JointFeedback f;
  f.valid_fields = 1 | 2 | 4;
  f.time = static_cast<float>(js.time_s);
  for (int j = 0; j < 7; ++j) {
    f.pos[static_cast<std::size_t>(j)] = static_cast<float>(js.position_rad[j]);
    f.vel[static_cast<std::size_t>(j)] = static_cast<float>(js.velocity_rad_s[j]);
  }
  const auto a = sm::frame(sm::encode(s)), b = sm::frame(sm::encode(f));
  for (auto it = state_clients_.begin(); it != state_clients_.end();) {
    auto& q = it->backlog;
    bool keep = q.size() + a.size() + b.size() <= settings_.max_state_backlog_bytes;
    if (keep) {
      q.insert(q.end(), a.begin(), a.end());
      q.insert(q.end(), b.begin(), b.end());
      try {
        const std::size_t n = it->stream.send_some(q.data(), q.size());
        q.erase(q.begin(), q.begin() + static_cast<std::ptrdiff_t>(n));
      } catch (const drivers::NetError&) {  // the client has gone
        keep = false;
      }
    }
    if (keep) {
      ++it;
    } else {
      it = state_clients_.erase(it);
      ++state_clients_dropped;
    }
  }
}

void MotoRosEmulator::step() {
  // Every connection waiting is taken, and one beyond the limits closed at once (as MotoROS
  // does): none of them holds a descriptor. Running out of descriptors refuses only the
  // connections that come meanwhile.
  try {
    while (auto c = state_listener_.accept(0.0)) {
      if (state_clients_.size() >= settings_.max_state_clients) {
        ++connections_refused;
        continue;  // closed as it goes out of scope
      }
      if (settings_.state_send_buffer_bytes > 0)
        c->set_send_buffer(settings_.state_send_buffer_bytes);
      state_clients_.push_back({std::move(*c), {}});
    }
  } catch (const drivers::NetError&) {
    ++connections_refused;
  }
  try {
    while (auto c = motion_listener_.accept(0.0)) {
      if (motion_) {
        ++connections_refused;  // "Motion server already connected... not accepting"
        continue;
      }
      motion_ = std::move(*c);
    }
  } catch (const drivers::NetError&) {
    ++connections_refused;
  }
  if (motion_) {
    std::optional<std::vector<std::uint8_t>> got;
    try {
      got = motion_->receive_some();
    } catch (const drivers::NetError&) {
      got.reset();
    }
    if (!got) {
      drop_motion("client closed the connection");
    } else {
      inbox_.insert(inbox_.end(), got->begin(), got->end());
      try {
        while (motion_) {
          auto m = sm::take_message(inbox_);
          if (!m) break;
          handle(*m);
        }
      } catch (const sm::DecodeError&) {
        drop_motion("undecodable stream");
      }
    }
  }
  if (world_->time() >= next_state_) {
    send_state();
    next_state_ = world_->time() + settings_.state_period_s;
  }
}

// ------------------------------------------------------------------ serve

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}
}  // namespace

int serve(const LoadedScenario& ls, const ServeOptions& o) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto world = sim::make_world(ls.cell, ls.scenario.seed);
  sim::SimRobot robot(world, sim::load_sim_robot_settings(ls.scenario.robot.settings));
  sim::SimTracker tracker(world, sim::load_tracker_settings(ls.scenario.tracker.settings));
  const sim::GroundTruth truth(world);
  const sim::TaskCurve curve = truth.curve(ls.cell.task);
  sim::Operator op(world, ls.operator_settings);
  const Eigen::Vector3d pen_away = twin_operator::pen_away();
  op.hold(pen_away);
  bool recording = false;
  // The operator acts out the takes the run's guided procedure asks for, in its order: the
  // pen's pivot calibration first (unless the scenario gives a calibrated tip), then the
  // demonstration, for every further take.
  bool pivot_next = !ls.setup.pen_tip_offset;

  std::unique_ptr<drivers::NatNetServer> natnet;
  if (o.natnet) {
    drivers::NatNetServerSettings ns;
    ns.command_port = o.natnet_port;
    // Motive's pair: frames from the port after the command port (1510, 1511).
    ns.data_port = o.natnet_port == 0 ? 0 : o.natnet_port + 1;
    ns.multicast = o.multicast;
    ns.left_handed = o.left_handed;
    const auto dot = o.natnet_version.find('.');
    ns.version = {static_cast<std::uint8_t>(std::stoi(o.natnet_version.substr(0, dot))),
                  static_cast<std::uint8_t>(std::stoi(o.natnet_version.substr(dot + 1))), 0, 0};
    ns.frame_rate_hz = tracker.rate_hz();
    // Each rigid body described with its markers, as Motive lists an asset's (offsets in the
    // body frame, passive markers: active label 0).
    auto model = drivers::model_def(tracker.body_names());
    for (auto& rb : model.rigid_bodies) {
      int k = 0;
      for (const auto& p : tracker.marker_layout(rb.name)) {
        drivers::natnet::RigidBodyMarkerDesc m;
        m.offset = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                    static_cast<float>(o.left_handed ? -p.z() : p.z())};
        m.name = rb.name + "_" + std::to_string(++k);
        rb.markers.push_back(m);
      }
    }
    natnet = std::make_unique<drivers::NatNetServer>(ns, std::move(model));
    natnet->on_command = [&](const std::string& cmd) -> std::string {
      if (cmd == "StartRecording") {
        if (!recording && pivot_next)
          twin_operator::pivot(op);
        else if (!recording)
          op.start(curve);
        pivot_next = false;
        recording = true;
        return "OK";
      }
      if (cmd == "StopRecording") {
        if (recording) op.hold(pen_away);
        recording = false;
        return "OK";
      }
      // The echo is cut: a request near UDP's 64 kB would not fit in a reply.
      return "Unrecognized command: " + cmd.substr(0, 200) + (cmd.size() > 200 ? "..." : "");
    };
    // A client connecting is a new run (a trainee's next attempt): its takes start over.
    natnet->on_connect = [&] {
      if (!recording) pivot_next = !ls.setup.pen_tip_offset;
    };
  }
  std::unique_ptr<MotoRosEmulator> motoros;
  if (o.motoros) {
    MotoRosEmulatorSettings ms;
    ms.motion_port = o.motion_port;
    ms.state_port = o.state_port;
    motoros = std::make_unique<MotoRosEmulator>(world, robot, ms);
  }
  std::cerr << "tracetwin serve: "
            << (natnet ? "NatNet on udp 127.0.0.1:" + std::to_string(natnet->command_port()) + " "
                       : "")
            << (motoros ? "MotoROS on tcp 127.0.0.1:" + std::to_string(motoros->motion_port()) +
                              "/" + std::to_string(motoros->state_port()) + " "
                        : "")
            << "(speed " << o.speed << "x)\n";
  if (!o.ready_file.empty()) std::ofstream(o.ready_file) << "ready\n";

  const auto wall0 = std::chrono::steady_clock::now();
  const double sim0 = world->time();
  while (!g_stop) {
    if (o.seconds > 0.0 && world->time() - sim0 >= o.seconds) break;
    hal::TrackerFrame f = tracker.next_frame();  // advances the world by one frame
    if (recording && op.done()) {  // the demonstration is over: the operator stops the take
      recording = false;
      op.hold(pen_away);
    }
    f.recording = recording;
    if (natnet) {
      natnet->publish(drivers::to_natnet(f));
      natnet->poll(0.0);
    }
    if (motoros) motoros->step();
    if (o.speed > 0.0) {
      const auto due = wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>((world->time() - sim0) / o.speed));
      std::this_thread::sleep_until(due);
    }
  }
  std::cerr << "tracetwin serve: stopped at simulated t = " << world->time() << " s\n";
  return 0;
}

}  // namespace tracetwin::tools
