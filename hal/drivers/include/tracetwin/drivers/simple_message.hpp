// ROS-Industrial simple_message as the Motoman controller's MotoROS speaks it (REFERENCE.md §7:
// ros-industrial/motoman SimpleMessage.h, MotionServer.c). TCP, little-endian on DX100, DX200
// and YRC1000: `int32 length` (header + body bytes), header `int32 msg_type, comm_type,
// reply_code`, then the body. Encoding and decoding only; no sockets.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tracetwin::drivers::simple_message {

constexpr int kMotionPort = 50240;
constexpr int kStatePort = 50241;
constexpr int kMaxJoints = 10;  ///< ROS_MAX_JOINT

enum MsgType : std::int32_t {
  kRobotStatus = 13,
  kJointTrajPtFull = 14,
  kJointFeedback = 15,
  kMotoMotionCtrl = 2001,
  kMotoMotionReply = 2002,
};
enum CommType : std::int32_t { kTopic = 1, kServiceRequest = 2, kServiceReply = 3 };
enum ReplyCode : std::int32_t { kReplyInvalid = 0, kReplySuccess = 1, kReplyFailure = 2 };

enum Command : std::int32_t {
  kCheckMotionReady = 200101,
  kCheckQueueCount = 200102,
  kStopMotion = 200111,
  kStartServos = 200112,
  kStopServos = 200113,
  kResetAlarm = 200114,
  kStartTrajMode = 200121,
  kStopTrajMode = 200122,
  kDisconnect = 200130,
};
enum Result : std::int32_t {
  kSuccess = 0,
  kBusy = 1,
  kFailure = 2,
  kInvalid = 3,
  kAlarm = 4,
  kNotReady = 5,
  kMpFailure = 6,
};
// Subcodes of INVALID (3000...) and NOT_READY (5000...).
enum Subcode : std::int32_t {
  kInvalidUnspecified = 3000,
  kInvalidMsgSize = 3001,
  kInvalidMsgHeader = 3002,
  kInvalidMsgType = 3003,
  kInvalidGroupNo = 3004,
  kInvalidSequence = 3005,
  kInvalidCommand = 3006,
  kInvalidData = 3010,
  kInvalidDataStartPos = 3011,
  kInvalidDataPosition = 3012,
  kInvalidDataSpeed = 3013,
  kInvalidDataAccel = 3014,
  kInvalidDataInsufficient = 3015,
  kInvalidDataTime = 3016,
  kInvalidDataToolNo = 3017,
  kNotReadyUnspecified = 5000,
  kNotReadyAlarm = 5001,
  kNotReadyError = 5002,
  kNotReadyEstop = 5003,
  kNotReadyNotPlay = 5004,
  kNotReadyNotRemote = 5005,
  kNotReadyServoOff = 5006,
  kNotReadyHold = 5007,
  kNotReadyNotStarted = 5008,
  kNotReadyWaitingRos = 5009,
  kNotReadySkillSend = 5010,
  kNotReadyPflActive = 5011,
  kNotReadyIncMoveError = 5012,
};
/// "INVALID (subcode 3011 INVALID_DATA_START_POS: the trajectory's first point is not the
/// current position)"; every result and subcode has its words.
std::string describe(std::int32_t result, std::int32_t subcode);
std::string command_name(std::int32_t command);

class DecodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Header {
  std::int32_t msg_type = 0, comm_type = kTopic, reply_code = kReplyInvalid;
};
struct Message {
  Header header;
  std::vector<std::uint8_t> body;
};
/// The message with its length prefix, ready for the socket.
std::vector<std::uint8_t> frame(const Message& m);
/// Takes one whole message off the front of a stream buffer; nullopt while it is incomplete.
/// Throws DecodeError for a length no message can have (< 12 or > 1024 bytes).
std::optional<Message> take_message(std::vector<std::uint8_t>& buffer);
/// Decodes a length prefix (4 bytes) and checks it.
std::size_t body_length(const std::vector<std::uint8_t>& prefix);
Message parse(const std::vector<std::uint8_t>& header_and_body);

using Joints = std::array<float, kMaxJoints>;

struct RobotStatus {  // 28 bytes; TriState: -1 unknown, 0 off, 1 on
  std::int32_t drives_powered = -1, e_stopped = -1, error_code = 0, in_error = -1, in_motion = -1,
               mode = -1, motion_possible = -1;  // mode: 1 manual, 2 auto
};
struct JointTrajPtFull {                                   // 136 bytes
  std::int32_t group = 0, sequence = 0, valid_fields = 0;  // 1 time, 2 pos, 4 vel, 8 acc
  float time = 0.0f;
  Joints pos{}, vel{}, acc{};
};
struct JointFeedback {  // 132 bytes
  std::int32_t group = 0, valid_fields = 0;
  float time = 0.0f;
  Joints pos{}, vel{}, acc{};
};
struct MotionCtrl {  // 52 bytes
  std::int32_t group = 0, sequence = 0, command = 0;
  Joints data{};
};
struct MotionReply {  // 60 bytes
  std::int32_t group = 0, sequence = 0, command = 0, result = 0, subcode = 0;
  Joints data{};
};

Message encode(const RobotStatus& s);
Message encode(const JointTrajPtFull& p, CommType comm = kServiceRequest);
Message encode(const JointFeedback& f);
Message encode(const MotionCtrl& c);
Message encode(const MotionReply& r);
/// Each checks the message type and the body size, and throws DecodeError naming both.
RobotStatus decode_status(const Message& m);
JointTrajPtFull decode_traj_point(const Message& m);
JointFeedback decode_feedback(const Message& m);
MotionCtrl decode_ctrl(const Message& m);
MotionReply decode_reply(const Message& m);

}  // namespace tracetwin::drivers::simple_message
