// The NatNet streaming protocol (OptiTrack Motive), packets only: encoding and decoding,
// no sockets. Layouts from REFERENCE.md §5 (NaturalPoint's NatNetClient.py, the SDK's
// PacketClient.cpp): UDP, little-endian, packed; every message is `uint16 id; uint16 nBytes;`
// then nBytes of payload. The NatNet version from SERVERINFO decides every later decode.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace tracetwin::drivers::natnet {

enum MessageId : std::uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kDisconnectByTimeout = 11,
  kEchoRequest = 12,   ///< clock sync: a client's uint64 stamp ...
  kEchoResponse = 13,  ///< ... echoed, then the server's high-resolution clock (uint64)
  kDiscovery = 14,
  kUnrecognizedRequest = 100,
};

constexpr int kCommandPort = 1510;
constexpr int kDataPort = 1511;
constexpr const char* kMulticastGroup = "239.255.42.99";
constexpr std::size_t kMaxPacket = 4 + 65535;  ///< header + the largest nBytes

struct Version {
  std::uint8_t major = 0, minor = 0, build = 0, revision = 0;
  /// From 4.1 every section count is followed by an int32 byte size.
  bool has_byte_sizes() const { return major > 4 || (major == 4 && minor >= 1); }
  std::string str() const;
};
/// The versions this decoder understands (rigid bodies without per-body markers: ≥ 3.0).
bool supported(const Version& v);

/// A packet that cannot be decoded: truncated, oversized, inconsistent, or of a version this
/// decoder does not read. The message says which and where.
class DecodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// SERVERINFO: sSender (name, app version, NatNet version) and, from NatNet 3.0 on, the
/// connection part of sSender_Server (the SDK's NatNetTypes.h 3.0 and 4.x): the server's
/// high-resolution clock frequency, its data port, multicast or not, the multicast group.
struct ServerInfo {
  std::string application;  ///< char[256]
  std::array<std::uint8_t, 4> app_version{};
  Version natnet;
  std::uint64_t clock_frequency = 0;  ///< ticks per second of the frames' uint64 stamps
  std::uint16_t data_port = 0;
  bool multicast = false;
  std::array<std::uint8_t, 4> multicast_group{};
};

/// One rigid body of a frame (NatNet ≥ 3: 38 bytes).
struct RigidBody {
  std::int32_t id = 0;
  std::array<float, 3> position{};  ///< metres
  std::array<float, 4> quat{};      ///< qx, qy, qz, qw
  float mean_error = 0.0f;          ///< mean marker error, m
  std::int16_t params = 0;          ///< bit 0: tracking valid
  bool tracking_valid() const { return (params & 0x01) != 0; }
};

struct LabeledMarker {
  std::int32_t id = 0;  ///< model id << 16 | marker id
  std::array<float, 3> position{};
  float size = 0.0f;
  std::int16_t params = 0;
  float residual = 0.0f;
};

struct FrameOfData {
  std::int32_t frame_number = 0;
  std::vector<RigidBody> rigid_bodies;
  std::vector<LabeledMarker> labeled_markers;
  std::uint32_t timecode = 0, timecode_sub = 0;
  double timestamp = 0.0;  ///< seconds since the server started
  std::uint64_t stamp_mid_exposure = 0, stamp_data_received = 0, stamp_transmit = 0;
  std::uint32_t precision_seconds = 0, precision_fraction = 0;  ///< NatNet ≥ 4
  std::int16_t params = 0;  ///< bit 0: recording, bit 1: tracked models changed
  bool recording() const { return (params & 0x01) != 0; }
  // Counted but not kept (the pipeline does not use them).
  int marker_sets = 0, legacy_markers = 0, skeletons = 0, assets = 0, force_plates = 0, devices = 0;
};

struct RigidBodyMarkerDesc {
  std::array<float, 3> offset{};
  std::int32_t active_label = 0;
  std::string name;  ///< NatNet ≥ 4
};
struct RigidBodyDescription {
  std::string name;
  std::int32_t id = 0, parent_id = -1;
  std::array<float, 3> offset{};
  std::vector<RigidBodyMarkerDesc> markers;
};
struct MarkerSetDescription {
  std::string name;
  std::vector<std::string> markers;
};
struct ModelDef {
  std::vector<MarkerSetDescription> marker_sets;
  std::vector<RigidBodyDescription> rigid_bodies;
  int skipped = 0;  ///< descriptions of other kinds (skeletons, force plates, ...) in 4.1 packets
};

/// A whole message with its header.
struct Message {
  std::uint16_t id = 0;
  std::vector<std::uint8_t> payload;
};
/// Splits a datagram into id and payload; throws DecodeError when it is shorter than its
/// header says (truncated) or longer (oversized, trailing bytes).
/// allow_trailing: bytes after the stated payload are ignored (a server reading requests:
/// NaturalPoint's NatNetClient.py sends an empty request as its header and one NUL), else they
/// are a DecodeError (a frame must be exactly as long as it says).
Message split(const std::uint8_t* data, std::size_t size, bool allow_trailing = false);
/// Frames carry the precision timestamp (two uint32) from NatNet 4.1 on: NaturalPoint's
/// libNatNet 4.1.1 misreads a 4.0 frame that has it (measured against it on loopback; the SDK sample's
/// frame suffix marks it "Version 4.1 and later").
bool has_precision_timestamp(const Version& v);
std::vector<std::uint8_t> pack(std::uint16_t id, const std::vector<std::uint8_t>& payload);

/// CONNECT: "Ping", padding, and the NatNet version the client asks for (bytes 265..268).
std::vector<std::uint8_t> encode_connect(const Version& requested);
Version decode_connect_version(const std::vector<std::uint8_t>& payload);
std::vector<std::uint8_t> encode_server_info(const ServerInfo& info);
ServerInfo decode_server_info(const std::vector<std::uint8_t>& payload);
/// A zero-terminated string payload (REQUEST, RESPONSE, MESSAGESTRING).
std::vector<std::uint8_t> encode_string(const std::string& s);
/// ECHORESPONSE: the request's stamp, then the server's clock (NatNet 3.0+ clock sync).
std::vector<std::uint8_t> encode_echo_response(std::uint64_t request_stamp,
                                               std::uint64_t server_ticks);
std::string decode_string(const std::vector<std::uint8_t>& payload);

std::vector<std::uint8_t> encode_model_def(const ModelDef& m, const Version& v);
ModelDef decode_model_def(const std::vector<std::uint8_t>& payload, const Version& v);
std::vector<std::uint8_t> encode_frame(const FrameOfData& f, const Version& v);
/// Decodes every section of a frame of data (marker sets, legacy markers, rigid bodies,
/// skeletons, assets, labeled markers, force plates, devices, suffix); checks 4.1's byte
/// sizes against what each section holds and that the payload ends where the frame does.
FrameOfData decode_frame(const std::vector<std::uint8_t>& payload, const Version& v);

}  // namespace tracetwin::drivers::natnet
