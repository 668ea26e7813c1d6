#include "tracetwin/drivers/simple_message.hpp"

#include <cstring>
#include <map>

#include "wire.hpp"

namespace tracetwin::drivers::simple_message {

namespace {
using Reader = wire::Reader<DecodeError>;
using wire::Writer;
constexpr std::size_t kHeaderBytes = 12;
constexpr std::size_t kMaxMessage = 1024;

void put(Writer& w, const Joints& j) {
  for (float x : j) w.put<float>(x);
}
Joints get_joints(Reader& r, const char* f) {
  Joints j{};
  for (float& x : j) x = r.get<float>(f);
  return j;
}
Message make(std::int32_t type, std::int32_t comm, std::int32_t reply, Writer& w) {
  Message m;
  m.header = {type, comm, reply};
  m.body = std::move(w.data());
  return m;
}
Reader body_reader(const Message& m, std::int32_t type, std::size_t bytes, const char* name) {
  if (m.header.msg_type != type) {
    throw DecodeError(std::string("simple_message: expected ") + name + " (type " +
                      std::to_string(type) + "), got type " + std::to_string(m.header.msg_type));
  }
  if (m.body.size() != bytes) {
    throw DecodeError(std::string("simple_message: ") + name + " body has " +
                      std::to_string(m.body.size()) + " bytes, expected " + std::to_string(bytes));
  }
  return Reader(m.body.data(), m.body.size(), std::string("simple_message ") + name);
}
}  // namespace

std::string command_name(std::int32_t c) {
  static const std::map<std::int32_t, const char*> names = {
      {kCheckMotionReady, "CHECK_MOTION_READY"},
      {kCheckQueueCount, "CHECK_QUEUE_CNT"},
      {kStopMotion, "STOP_MOTION"},
      {kStartServos, "START_SERVOS"},
      {kStopServos, "STOP_SERVOS"},
      {kResetAlarm, "RESET_ALARM"},
      {kStartTrajMode, "START_TRAJ_MODE"},
      {kStopTrajMode, "STOP_TRAJ_MODE"},
      {kDisconnect, "DISCONNECT"},
      {kJointTrajPtFull, "JOINT_TRAJ_PT_FULL"}};
  const auto it = names.find(c);
  return it == names.end() ? "command " + std::to_string(c) : it->second;
}

std::string describe(std::int32_t result, std::int32_t subcode) {
  static const std::map<std::int32_t, const char*> results = {
      {kSuccess, "SUCCESS"},     {kBusy, "BUSY"},   {kFailure, "FAILURE"},
      {kInvalid, "INVALID"},     {kAlarm, "ALARM"}, {kNotReady, "NOT_READY"},
      {kMpFailure, "MP_FAILURE"}};
  static const std::map<std::int32_t, const char*> subcodes = {
      {kInvalidUnspecified, "INVALID_UNSPECIFIED: the controller gave no detail"},
      {kInvalidMsgSize, "INVALID_MSGSIZE: the message has the wrong size"},
      {kInvalidMsgHeader, "INVALID_MSGHEADER: the message header is invalid"},
      {kInvalidMsgType, "INVALID_MSGTYPE: the controller does not take this message type"},
      {kInvalidGroupNo, "INVALID_GROUPNO: no such control group"},
      {kInvalidSequence, "INVALID_SEQUENCE: the point's sequence number is out of order"},
      {kInvalidCommand, "INVALID_COMMAND: unknown command"},
      {kInvalidData, "INVALID_DATA: the point's data is invalid"},
      {kInvalidDataStartPos,
       "INVALID_DATA_START_POS: the trajectory's first point is not the current position"},
      {kInvalidDataPosition, "INVALID_DATA_POSITION: a joint position is beyond its limit"},
      {kInvalidDataSpeed, "INVALID_DATA_SPEED: a joint would move faster than its limit"},
      {kInvalidDataAccel, "INVALID_DATA_ACCEL: a joint would accelerate beyond its limit"},
      {kInvalidDataInsufficient,
       "INVALID_DATA_INSUFFICIENT: the point lacks the time or the positions"},
      {kInvalidDataTime, "INVALID_DATA_TIME: the point's time is not after the previous one"},
      {kInvalidDataToolNo, "INVALID_DATA_TOOLNO: invalid tool number"},
      {kNotReadyUnspecified, "NOT_READY_UNSPECIFIED: the controller is not ready"},
      {kNotReadyAlarm, "NOT_READY_ALARM: an alarm is active (reset it on the pendant)"},
      {kNotReadyError, "NOT_READY_ERROR: an error is active"},
      {kNotReadyEstop, "NOT_READY_ESTOP: the emergency stop is pressed"},
      {kNotReadyNotPlay, "NOT_READY_NOT_PLAY: the pendant is not in play mode"},
      {kNotReadyNotRemote, "NOT_READY_NOT_REMOTE: the pendant is not in remote mode"},
      {kNotReadyServoOff, "NOT_READY_SERVO_OFF: the servos are off"},
      {kNotReadyHold, "NOT_READY_HOLD: hold is on"},
      {kNotReadyNotStarted, "NOT_READY_NOT_STARTED: trajectory mode has not been started"},
      {kNotReadyWaitingRos, "NOT_READY_WAITING_ROS: the INIT_ROS job is not waiting"},
      {kNotReadySkillSend, "NOT_READY_SKILLSEND: a SKILLSEND is active"},
      {kNotReadyPflActive, "NOT_READY_PFL_ACTIVE: power and force limiting stopped the robot"},
      {kNotReadyIncMoveError, "NOT_READY_INC_MOVE_ERROR: the increment move failed"}};
  const auto r = results.find(result);
  std::string s = r == results.end() ? "result " + std::to_string(result) : r->second;
  if (subcode != 0) {
    const auto c = subcodes.find(subcode);
    s += " (subcode " + std::to_string(subcode) + " " +
         (c == subcodes.end() ? std::string("unknown") : c->second) + ")";
  }
  return s;
}

std::vector<std::uint8_t> frame(const Message& m) {
  Writer w;
  w.put<std::int32_t>(static_cast<std::int32_t>(kHeaderBytes + m.body.size()));
  w.put<std::int32_t>(m.header.msg_type);
  w.put<std::int32_t>(m.header.comm_type);
  w.put<std::int32_t>(m.header.reply_code);
  w.bytes(m.body.data(), m.body.size());
  return std::move(w.data());
}

std::size_t body_length(const std::vector<std::uint8_t>& prefix) {
  std::int32_t n = 0;
  if (prefix.size() < 4) throw DecodeError("simple_message: truncated length prefix");
  std::memcpy(&n, prefix.data(), 4);
  if (n < static_cast<std::int32_t>(kHeaderBytes) || n > static_cast<std::int32_t>(kMaxMessage)) {
    throw DecodeError("simple_message: length " + std::to_string(n) +
                      " is not a message's (12 to 1024 bytes; byte-swapped FS100 stream?)");
  }
  return static_cast<std::size_t>(n);
}

Message parse(const std::vector<std::uint8_t>& hb) {
  Reader r(hb.data(), hb.size(), "simple_message header");
  Message m;
  m.header.msg_type = r.get<std::int32_t>("msg_type");
  m.header.comm_type = r.get<std::int32_t>("comm_type");
  m.header.reply_code = r.get<std::int32_t>("reply_code");
  m.body.assign(hb.begin() + kHeaderBytes, hb.end());
  return m;
}

std::optional<Message> take_message(std::vector<std::uint8_t>& buf) {
  if (buf.size() < 4) return std::nullopt;
  const std::size_t n = body_length(buf);
  if (buf.size() < 4 + n) return std::nullopt;
  Message m =
      parse(std::vector<std::uint8_t>(buf.begin() + 4, buf.begin() + 4 + static_cast<long>(n)));
  buf.erase(buf.begin(), buf.begin() + 4 + static_cast<long>(n));
  return m;
}

Message encode(const RobotStatus& s) {
  Writer w;
  for (std::int32_t v : {s.drives_powered, s.e_stopped, s.error_code, s.in_error, s.in_motion,
                         s.mode, s.motion_possible})
    w.put<std::int32_t>(v);
  return make(kRobotStatus, kTopic, kReplyInvalid, w);
}

Message encode(const JointTrajPtFull& p, CommType comm) {
  Writer w;
  w.put<std::int32_t>(p.group);
  w.put<std::int32_t>(p.sequence);
  w.put<std::int32_t>(p.valid_fields);
  w.put<float>(p.time);
  put(w, p.pos);
  put(w, p.vel);
  put(w, p.acc);
  return make(kJointTrajPtFull, comm, kReplyInvalid, w);
}

Message encode(const JointFeedback& f) {
  Writer w;
  w.put<std::int32_t>(f.group);
  w.put<std::int32_t>(f.valid_fields);
  w.put<float>(f.time);
  put(w, f.pos);
  put(w, f.vel);
  put(w, f.acc);
  return make(kJointFeedback, kTopic, kReplyInvalid, w);
}

Message encode(const MotionCtrl& c) {
  Writer w;
  w.put<std::int32_t>(c.group);
  w.put<std::int32_t>(c.sequence);
  w.put<std::int32_t>(c.command);
  put(w, c.data);
  return make(kMotoMotionCtrl, kServiceRequest, kReplyInvalid, w);
}

Message encode(const MotionReply& r) {
  Writer w;
  w.put<std::int32_t>(r.group);
  w.put<std::int32_t>(r.sequence);
  w.put<std::int32_t>(r.command);
  w.put<std::int32_t>(r.result);
  w.put<std::int32_t>(r.subcode);
  put(w, r.data);
  return make(kMotoMotionReply, kServiceReply, r.result == kSuccess ? kReplySuccess : kReplyFailure,
              w);
}

RobotStatus decode_status(const Message& m) {
  Reader r = body_reader(m, kRobotStatus, 28, "ROBOT_STATUS");
  RobotStatus s;
  s.drives_powered = r.get<std::int32_t>("drives_powered");
  s.e_stopped = r.get<std::int32_t>("e_stopped");
  s.error_code = r.get<std::int32_t>("error_code");
  s.in_error = r.get<std::int32_t>("in_error");
  s.in_motion = r.get<std::int32_t>("in_motion");
  s.mode = r.get<std::int32_t>("mode");
  s.motion_possible = r.get<std::int32_t>("motion_possible");
  return s;
}

JointTrajPtFull decode_traj_point(const Message& m) {
  Reader r = body_reader(m, kJointTrajPtFull, 136, "JOINT_TRAJ_PT_FULL");
  JointTrajPtFull p;
  p.group = r.get<std::int32_t>("group");
  p.sequence = r.get<std::int32_t>("sequence");
  p.valid_fields = r.get<std::int32_t>("valid_fields");
  p.time = r.get<float>("time");
  p.pos = get_joints(r, "pos");
  p.vel = get_joints(r, "vel");
  p.acc = get_joints(r, "acc");
  return p;
}

JointFeedback decode_feedback(const Message& m) {
  Reader r = body_reader(m, kJointFeedback, 132, "JOINT_FEEDBACK");
  JointFeedback f;
  f.group = r.get<std::int32_t>("group");
  f.valid_fields = r.get<std::int32_t>("valid_fields");
  f.time = r.get<float>("time");
  f.pos = get_joints(r, "pos");
  f.vel = get_joints(r, "vel");
  f.acc = get_joints(r, "acc");
  return f;
}

MotionCtrl decode_ctrl(const Message& m) {
  Reader r = body_reader(m, kMotoMotionCtrl, 52, "MOTO_MOTION_CTRL");
  MotionCtrl c;
  c.group = r.get<std::int32_t>("group");
  c.sequence = r.get<std::int32_t>("sequence");
  c.command = r.get<std::int32_t>("command");
  c.data = get_joints(r, "data");
  return c;
}

MotionReply decode_reply(const Message& m) {
  Reader r = body_reader(m, kMotoMotionReply, 60, "MOTO_MOTION_REPLY");
  MotionReply p;
  p.group = r.get<std::int32_t>("group");
  p.sequence = r.get<std::int32_t>("sequence");
  p.command = r.get<std::int32_t>("command");
  p.result = r.get<std::int32_t>("result");
  p.subcode = r.get<std::int32_t>("subcode");
  p.data = get_joints(r, "data");
  return p;
}

}  // namespace tracetwin::drivers::simple_message
