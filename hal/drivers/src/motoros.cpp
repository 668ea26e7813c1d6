#include "tracetwin/drivers/motoros.hpp"

#include <chrono>
#include <cmath>
#include <sstream>

namespace tracetwin::drivers {

namespace sm = simple_message;

namespace {
double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
void sleep_s(double s) {
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
}
sm::Message read_message(TcpStream& s, double timeout_s) {
  const std::size_t n = sm::body_length(s.receive_exact(4, timeout_s));
  return sm::parse(s.receive_exact(n, timeout_s));
}
// A wait on the controller that ran past its deadline (the message names it).
struct DeadlineExceeded : std::runtime_error {
  using std::runtime_error::runtime_error;
};
}  // namespace

MotoRosSettings load_motoros_settings(hal::ConfigSection s) {
  MotoRosSettings m;
  m.host = s.text("host", m.host);
  m.motion_port = static_cast<int>(s.integer("motion_port", m.motion_port, 1, 65535));
  m.state_port = static_cast<int>(s.integer("state_port", m.state_port, 1, 65535));
  m.group = static_cast<int>(s.integer("group", m.group, 0, 3));
  m.timeout_s = s.number("timeout_s", m.timeout_s, 0.01, 600.0);
  m.point_period_s = 1e-3 * s.number("point_period_ms", 1e3 * m.point_period_s, 1.0, 1000.0);
  m.busy_retry_s = 1e-3 * s.number("busy_retry_ms", 1e3 * m.busy_retry_s, 0.1, 1000.0);
  m.settle_tolerance_rad =
      1e-3 * s.number("settle_tolerance_mrad", 1e3 * m.settle_tolerance_rad, 1e-4, 100.0);
  m.e_joint_rad = M_PI / 180.0 * s.number("e_joint_deg", 0.0, -170.0, 170.0);
  m.motion.control_period_s =
      1e-3 * s.number("control_period_ms", 1e3 * m.motion.control_period_s, 1.0, 100.0);
  m.motion.linear_accel_m_s2 =
      1e-3 * s.number("linear_accel_mm_s2", 1e3 * m.motion.linear_accel_m_s2, 1.0, 1e5);
  m.motion.rotation_speed_rad_s =
      M_PI / 180.0 *
      s.number("rotation_speed_deg_s", 180.0 / M_PI * m.motion.rotation_speed_rad_s, 1.0, 400.0);
  s.finish();
  return m;
}

struct MotoRosRobot::State {
  std::mutex mutex;
  sm::RobotStatus status;
  sm::JointFeedback feedback;
  bool have_status = false, have_feedback = false;
  std::string error;
  std::atomic<bool> stop{false};
  std::uint64_t feedbacks = 0;
};

MotoRosRobot::MotoRosRobot(const MotoRosSettings& settings)
    : settings_(settings), chain_(hal::ia20_nominal()) {
  ik_.held = {{2, settings_.e_joint_rad}};
}

MotoRosRobot::~MotoRosRobot() {
  try {
    disconnect();
  } catch (...) {  // the controller may be gone; nothing to report from a destructor
  }
}

std::string MotoRosRobot::where() const {
  return "motoros: " + settings_.host + ":" + std::to_string(settings_.motion_port);
}

void MotoRosRobot::connect() {
  if (state_) return;
  state_sock_ = std::make_unique<TcpStream>(
      TcpStream::connect(settings_.host, settings_.state_port, settings_.timeout_s));
  motion_ = std::make_unique<TcpStream>(
      TcpStream::connect(settings_.host, settings_.motion_port, settings_.timeout_s));
  state_ = std::make_shared<State>();
  state_thread_ = std::thread([st = state_, sock = state_sock_.get(), t = settings_.timeout_s] {
    try {
      while (!st->stop) {
        if (!sock->readable(0.05)) continue;
        const sm::Message m = read_message(*sock, t);
        std::lock_guard<std::mutex> lock(st->mutex);
        if (m.header.msg_type == sm::kRobotStatus) {
          st->status = sm::decode_status(m);
          st->have_status = true;
        } else if (m.header.msg_type == sm::kJointFeedback) {
          st->feedback = sm::decode_feedback(m);
          st->have_feedback = true;
          ++st->feedbacks;
        }
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(st->mutex);
      st->error = e.what();
    }
  });
  const double until = wall_now() + settings_.timeout_s;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      if (state_->have_status && state_->have_feedback) break;
      if (!state_->error.empty()) break;
    }
    if (wall_now() > until) break;
    sleep_s(0.002);
  }
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (!state_->have_status || !state_->have_feedback) {
    const std::string why = state_->error.empty()
                                ? "nothing within " + std::to_string(settings_.timeout_s) + " s"
                                : state_->error;
    throw std::runtime_error(
        "motoros: " + settings_.host + ":" + std::to_string(settings_.state_port) +
        ": no ROBOT_STATUS and JOINT_FEEDBACK on the state socket (" + why + ")");
  }
}

void MotoRosRobot::disconnect() {
  if (!state_) return;
  if (stream_thread_.joinable()) stream_thread_.join();
  try {
    if (motion_ && motion_->open()) {
      sm::MotionCtrl c;
      c.group = settings_.group;
      c.command = sm::kDisconnect;
      motion_->send_all(sm::frame(sm::encode(c)), settings_.timeout_s);
    }
  } catch (const NetError&) {  // already gone
  }
  state_->stop = true;
  if (state_thread_.joinable()) state_thread_.join();
  motion_.reset();
  state_sock_.reset();
  state_.reset();
  traj_mode_ = false;
}

void MotoRosRobot::require_state() const {
  if (!state_) throw std::runtime_error(where() + ": not connected");
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (!state_->error.empty())
    throw std::runtime_error("motoros: the state connection dropped: " + state_->error);
}

sm::MotionReply MotoRosRobot::request(const sm::Message& m, std::int32_t cmd, int sequence) {
  if (!motion_) throw std::runtime_error(where() + ": not connected");
  motion_->send_all(sm::frame(m), settings_.timeout_s);
  // Other replies (a stale answer, another message type) do not extend the wait.
  const double until = wall_now() + settings_.timeout_s;
  for (;;) {
    const double left = until - wall_now();
    if (left <= 0.0)
      throw DeadlineExceeded(where() + ": no reply to " + sm::command_name(cmd) + " (sequence " +
                             std::to_string(sequence) + ") within timeout_s " +
                             std::to_string(settings_.timeout_s) + " s");
    const sm::Message r = read_message(*motion_, left);
    if (r.header.msg_type != sm::kMotoMotionReply) continue;  // nothing else comes here
    const sm::MotionReply rep = sm::decode_reply(r);
    if (rep.command == cmd && rep.sequence == sequence) return rep;
  }
}

void MotoRosRobot::command(std::int32_t cmd) {
  sm::MotionCtrl c;
  c.group = settings_.group;
  c.sequence = ++ctrl_sequence_;
  c.command = cmd;
  const sm::MotionReply r = request(sm::encode(c), cmd, c.sequence);
  if (r.result != sm::kSuccess) {
    throw std::runtime_error(where() + ": " + sm::command_name(cmd) +
                             " refused: " + sm::describe(r.result, r.subcode));
  }
}

void MotoRosRobot::set_servo(bool on) {
  require_state();
  if (streaming_) throw std::runtime_error(where() + ": servo change during a motion");
  command(on ? sm::kStartServos : sm::kStopServos);
  const double until = wall_now() + settings_.timeout_s;
  while (servo_on() != on) {
    if (wall_now() > until)
      throw std::runtime_error(where() + ": the status does not show the servos " +
                               (on ? "on" : "off"));
    sleep_s(0.002);
  }
}

bool MotoRosRobot::servo_on() const {
  if (!state_) return false;
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->status.drives_powered == 1;
}

hal::JointState MotoRosRobot::joint_state() {
  require_state();
  std::lock_guard<std::mutex> lock(state_->mutex);
  hal::JointState s;
  s.time_s = state_->feedback.time;
  s.names = chain_.joint_names();
  const int n = chain_.dof();
  s.position_rad.resize(n);
  s.velocity_rad_s.resize(n);
  for (int j = 0; j < n; ++j) {
    s.position_rad[j] = state_->feedback.pos[static_cast<std::size_t>(j)];
    s.velocity_rad_s[j] = state_->feedback.vel[static_cast<std::size_t>(j)];
  }
  return s;
}

Eigen::Isometry3d MotoRosRobot::flange_pose() {
  return chain_.forward(joint_state().position_rad);
}

Eigen::Isometry3d MotoRosRobot::forward_kinematics(const Eigen::VectorXd& q) const {
  return chain_.forward(q);
}

hal::IkResult MotoRosRobot::inverse_kinematics(const Eigen::Isometry3d& T,
                                               const std::optional<Eigen::VectorXd>& seed) const {
  Eigen::VectorXd q0;
  if (seed) {
    q0 = *seed;
  } else {
    q0 = const_cast<MotoRosRobot*>(this)->joint_state().position_rad;
  }
  const hal::IkSolution s = chain_.inverse(T, q0, ik_);
  return {s.ok, s.q, s.error};
}

void MotoRosRobot::start(const hal::ToolPoseTrajectory& traj) {
  if (traj.empty()) throw std::invalid_argument("robot: empty trajectory");
  const Eigen::VectorXd q0 = joint_state().position_rad;
  const auto q = hal::plan_tool_motion(chain_, ik_, q0, traj, settings_.motion);
  const double dt = settings_.motion.control_period_s;
  const auto step =
      static_cast<std::size_t>(std::max(1L, std::lround(settings_.point_period_s / dt)));
  hal::JointTrajectory jt;
  for (std::size_t k = 0; k < q.size(); k += step)
    jt.push_back({static_cast<double>(k) * dt, q[k]});
  if ((q.size() - 1) % step != 0) jt.push_back({static_cast<double>(q.size() - 1) * dt, q.back()});
  if (jt.size() == 1) jt.push_back({dt, q.back()});
  start(jt);
}

sm::MotionReply MotoRosRobot::send_point(const sm::JointTrajPtFull& p) {
  // The controller's queue drains as the robot reaches the queued points: timeout_s after
  // point k is due (its time from the start), nothing ahead of it can still fill the queue.
  const double until = stream_start_wall_ + static_cast<double>(p.time) + settings_.timeout_s;
  for (;;) {
    const sm::MotionReply r = request(sm::encode(p), sm::kJointTrajPtFull, p.sequence);
    if (r.result != sm::kBusy) return r;
    ++busy_;
    if (wall_now() > until) {
      std::ostringstream m;
      m << where() << ": trajectory point " << p.sequence << " still answered BUSY "
        << wall_now() - stream_start_wall_ << " s after the start (deadline: its time "
        << p.time << " s + timeout_s " << settings_.timeout_s
        << " s): the controller's motion queue does not drain";
      throw DeadlineExceeded(m.str());
    }
    sleep_s(settings_.busy_retry_s);
  }
}

void MotoRosRobot::start(const hal::JointTrajectory& traj) {
  require_state();
  if (traj.empty()) throw std::invalid_argument("robot: empty joint trajectory");
  if (streaming_ || traj_mode_)
    throw std::runtime_error(where() + ": start: a motion is still running");
  const int n = chain_.dof();
  std::vector<sm::JointTrajPtFull> points;
  if (traj.front().time_from_start_s > 0.0) {  // the controller wants the current position first
    points.push_back({});
    const Eigen::VectorXd q = joint_state().position_rad;
    for (int j = 0; j < n; ++j)
      points.back().pos[static_cast<std::size_t>(j)] = static_cast<float>(q[j]);
  }
  for (const auto& wp : traj) {
    if (wp.position_rad.size() != n)
      throw std::invalid_argument("robot: joint waypoint with " +
                                  std::to_string(wp.position_rad.size()) + " values, expected " +
                                  std::to_string(n));
    sm::JointTrajPtFull p;
    p.time = static_cast<float>(wp.time_from_start_s);
    for (int j = 0; j < n; ++j)
      p.pos[static_cast<std::size_t>(j)] = static_cast<float>(wp.position_rad[j]);
    points.push_back(p);
  }
  for (std::size_t k = 0; k < points.size(); ++k) {
    points[k].group = settings_.group;
    points[k].sequence = static_cast<std::int32_t>(k);
    points[k].valid_fields = 1 | 2 | 4;  // time, positions, velocities
    if (k > 0) {
      const float d = points[k].time - points[k - 1].time;
      for (int j = 0; j < n; ++j) {
        const auto i = static_cast<std::size_t>(j);
        points[k].vel[i] = d > 0.0f ? (points[k].pos[i] - points[k - 1].pos[i]) / d : 0.0f;
      }
    }
  }
  last_target_ = traj.back().position_rad;
  planned_s_ = points.back().time;
  command(sm::kCheckMotionReady);
  command(sm::kStartTrajMode);
  traj_mode_ = true;
  stream_start_wall_ = wall_now();
  const sm::MotionReply first = send_point(points.front());
  if (first.result != sm::kSuccess) {
    try {
      command(sm::kStopTrajMode);
    } catch (const std::exception&) {  // the refusal below is the error that matters
    }
    traj_mode_ = false;
    throw std::runtime_error(
        where() + ": trajectory point 0 refused: " + sm::describe(first.result, first.subcode));
  }
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    stream_error_.clear();
  }
  streaming_ = true;
  points.erase(points.begin());
  stream_thread_ =
      std::thread([this, pts = std::move(points)]() mutable { stream(std::move(pts)); });
}

void MotoRosRobot::stream(std::vector<sm::JointTrajPtFull> points) {
  std::size_t k = 0;
  try {
    for (; k < points.size(); ++k) {
      const sm::MotionReply r = send_point(points[k]);
      if (r.result != sm::kSuccess) {
        std::lock_guard<std::mutex> lock(error_mutex_);
        stream_error_ = where() + ": trajectory point " + std::to_string(points[k].sequence) +
                        " of " + std::to_string(points.size()) +
                        " refused: " + sm::describe(r.result, r.subcode);
        break;
      }
    }
    if (k < points.size()) {  // refused: stop the robot where it is
      sm::MotionCtrl c;
      c.group = settings_.group;
      c.sequence = -1;
      c.command = sm::kStopMotion;
      request(sm::encode(c), sm::kStopMotion, -1);
    }
  } catch (const DeadlineExceeded& e) {
    {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (stream_error_.empty()) stream_error_ = e.what();
    }
    try {  // stop the robot where it is; the deadline is the error that matters
      sm::MotionCtrl c;
      c.group = settings_.group;
      c.sequence = -1;
      c.command = sm::kStopMotion;
      request(sm::encode(c), sm::kStopMotion, -1);
    } catch (const std::exception&) {
      motion_.reset();
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    if (stream_error_.empty()) {
      stream_error_ = where() + ": the motion connection dropped mid-trajectory at point " +
                      std::to_string(k + 1) + " of " + std::to_string(points.size() + 1) + " (" +
                      e.what() + "); the controller stops the robot";
    }
    motion_.reset();
  }
  streaming_ = false;
}

void MotoRosRobot::join_stream() {
  if (stream_thread_.joinable()) stream_thread_.join();
  std::string err;
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    err.swap(stream_error_);
  }
  if (!err.empty()) {
    traj_mode_ = false;
    throw std::runtime_error(err);
  }
}

bool MotoRosRobot::motion_done() {
  if (streaming_) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    if (stream_error_.empty()) return false;
  }
  join_stream();
  require_state();
  if (!traj_mode_) return true;
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    if (state_->status.in_motion != 0) return false;
    for (int j = 0; j < chain_.dof(); ++j) {
      if (std::abs(state_->feedback.pos[static_cast<std::size_t>(j)] - last_target_[j]) >
          settings_.settle_tolerance_rad)
        return false;
    }
  }
  command(sm::kStopTrajMode);
  traj_mode_ = false;
  return true;
}

void MotoRosRobot::wait_motion_done() {
  const double until = wall_now() + planned_s_ + 30.0;
  while (!motion_done()) {
    if (wall_now() > until) {
      throw std::runtime_error(where() + ": the motion has not finished " +
                               std::to_string(planned_s_ + 30.0) + " s after it started");
    }
    sleep_s(0.001);
  }
}

}  // namespace tracetwin::drivers
