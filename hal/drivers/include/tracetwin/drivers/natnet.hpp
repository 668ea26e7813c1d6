// OptiTrack over NatNet: the tracker driver (a client of Motive's stream) and the server side
// the twin's emulator (`tracetwin serve natnet`) uses. Protocol facts: REFERENCE.md §5.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tracetwin/drivers/natnet_protocol.hpp"
#include "tracetwin/drivers/net.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::drivers {

struct NatNetBody {
  std::string name;   ///< the pipeline's name: pen, tool, scanner, work
  std::string asset;  ///< the rigid body's name in Motive (default: name)
};

struct NatNetSettings {
  std::string server = "127.0.0.1";         ///< `server`: Motive's address
  std::string local = "127.0.0.1";          ///< `local`: this machine's interface toward it
  int command_port = natnet::kCommandPort;  ///< `command_port`
  int data_port = natnet::kDataPort;        ///< `data_port` (multicast)
  bool multicast = false;                   ///< `multicast`: else unicast (frames to us)
  std::string multicast_group = natnet::kMulticastGroup;  ///< `multicast_group`
  natnet::Version request{4, 1, 0, 0};                    ///< `request_version` "4.1"
  double rate_hz = 120.0;    ///< `rate_hz`: the frame rate Motive is set to
  double timeout_s = 2.0;    ///< `timeout_s`: no frame for this long is an error
  double keepalive_s = 1.0;  ///< `keepalive_s`: unicast keep-alive period
  /// `max_backlog_s`: when more than this much stream has queued up unread (the pipeline was
  /// computing), the stale frames are dropped and the newest is returned.
  double max_backlog_s = 0.25;
  /// `left_handed`: the stream is left-handed (old Tracking Tools, thesis §4.1): z and the
  /// quaternion's z and w are negated on the way in.
  bool left_handed = false;
  /// `volume_radius_mm`: a rigid body farther than this from the tracking origin, or with a
  /// non-finite pose, is implausible and not valid (counted in implausible()). The default is
  /// beyond any room-sized capture volume; set your volume's size for a tighter check.
  double volume_radius_m = 30.0;
  std::vector<NatNetBody> bodies = {
      {"pen", "pen"}, {"tool", "tool"}, {"scanner", "scanner"}, {"work", "work"}};
};
/// Reads `devices.tracker` (besides `driver`); calls finish().
NatNetSettings load_natnet_settings(hal::ConfigSection section);

/// A tracker frame as Motive would stream it: body k gets streaming id k + 1; time in the
/// timestamp, `recording` in the params. For the emulator and tests.
natnet::FrameOfData to_natnet(const hal::TrackerFrame& frame);
/// The model definitions for bodies named `names` (ids 1, 2, ...).
natnet::ModelDef model_def(const std::vector<std::string>& names);

/// The thesis's left-handed conversion (§4.1), an involution: applied on both ends.
void mirror_z(natnet::RigidBody& body);

struct NatNetStats {
  std::uint64_t frames = 0;    ///< frames decoded
  std::uint64_t rejected = 0;  ///< packets that failed to decode (truncated, oversized, ...)
  std::uint64_t other = 0;     ///< other messages received
  std::uint64_t skipped = 0;   ///< stale frames dropped after the client fell behind
  std::uint64_t implausible = 0;  ///< body poses not finite or outside volume_radius_mm
  std::string last_error;      ///< why the last rejected packet was rejected
};

class NatNetTracker final : public hal::Tracker {
 public:
  /// Connects: CONNECT → SERVERINFO (the version decides the decode), REQUEST_MODELDEF →
  /// MODELDEF (rigid body names → ids). Throws std::runtime_error naming the server and
  /// what went wrong (no answer, unsupported version, a body Motive does not stream).
  explicit NatNetTracker(const NatNetSettings& settings);
  ~NatNetTracker() override;

  std::vector<std::string> body_names() const override;
  double rate_hz() const override { return settings_.rate_hz; }
  /// The next frame from the stream (a receiver thread queues them and keeps the unicast
  /// session alive meanwhile); undecodable packets are counted and skipped. When the caller
  /// has not asked for max_backlog_s, the queued frames are stale and dropped: the next one
  /// received is returned. Throws when no frame comes within timeout_s.
  hal::TrackerFrame next_frame() override;
  /// Averages the frames received after this call (frames queued before it are older than
  /// the moment asked about, e.g. the end of a robot motion, and are dropped).
  hal::RigidBodySample measure(const std::string& body, double duration_s) override;
  /// Motive's "StartRecording"; the response must not be an error.
  void start_recording() override;
  /// Motive's "StopRecording"; the response must not be an error.
  void stop_recording() override;
  /// Sends a Motive command string (REQUEST) and waits for its RESPONSE.
  std::string command(const std::string& text);

  const natnet::ServerInfo& server_info() const { return info_; }
  /// The UDP port this client receives on (unicast frames come here).
  int local_port() const { return command_->local_port(); }
  NatNetStats stats() const;
  /// The last frame returned, as it came off the wire (for tests).
  const natnet::FrameOfData& last_raw() const { return last_; }

 private:
  std::optional<natnet::Message> receive(UdpSocket& s, double timeout_s);
  /// A take's command (StartRecording, StopRecording); an error response throws.
  void take_command(const std::string& text);
  hal::TrackerFrame convert(const natnet::FrameOfData& raw) const;
  void receiver();
  NatNetSettings settings_;
  Endpoint server_;
  std::unique_ptr<UdpSocket> command_, data_;
  natnet::ServerInfo info_;
  std::map<std::string, int> ids_;  // pipeline name → streaming id
  mutable std::atomic<std::uint64_t> implausible_{0};
  natnet::FrameOfData last_;
  mutable std::mutex mutex_;  // guards what the receiver thread fills
  std::condition_variable arrived_;
  std::deque<natnet::FrameOfData> queue_;
  std::deque<std::pair<std::uint16_t, std::string>> responses_;
  NatNetStats stats_;
  double last_call_ = 0.0;  // wall clock of the last next_frame()
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct NatNetServerSettings {
  std::string bind = "127.0.0.1";
  int command_port = natnet::kCommandPort;
  int data_port = natnet::kDataPort;  ///< unicast frames come from here (0: any free port)
  bool multicast = false;  ///< also (or only) send frames to the multicast group
  std::string multicast_group = natnet::kMulticastGroup;
  natnet::Version version{4, 1, 0, 0};
  std::string application = "tracetwin NatNet emulator";
  bool left_handed = false;       ///< send a left-handed stream (the old Tracking Tools)
  double client_timeout_s = 5.0;  ///< a unicast client silent this long (wall clock) is dropped
  double frame_rate_hz = 120.0;   ///< the answer to the `FrameRate` command
  /// At most this many unicast clients; a CONNECT beyond them gets a MESSAGESTRING saying so.
  std::size_t max_clients = 64;
};

/// The server end: answers CONNECT (with its high-resolution clock: nanoseconds since it
/// started), REQUEST_MODELDEF, REQUEST_FRAMEOFDATA, KEEPALIVE, ECHOREQUEST (clock sync) and
/// command REQUESTs on the command port (`FrameRate` as the SDK reads it: a float32), and sends
/// each published frame to every unicast client from the data port (and the multicast group
/// when enabled), its clock stamps set where the publisher left them 0.
class NatNetServer {
 public:
  NatNetServer(const NatNetServerSettings& settings, natnet::ModelDef model);
  /// Handles the command messages waiting (waits up to timeout_s for the first).
  void poll(double timeout_s);
  void publish(natnet::FrameOfData frame);
  /// The port unicast frames are sent from (the data port, as Motive does).
  int data_port() const;
  /// Called for a REQUEST command string; returns the RESPONSE text.
  std::function<std::string(const std::string&)> on_command;
  /// Called for each CONNECT answered (a client may send several).
  std::function<void()> on_connect;
  std::size_t clients() const { return clients_.size(); }
  int command_port() const { return command_->local_port(); }
  std::uint64_t rejected() const { return rejected_; }

 private:
  NatNetServerSettings settings_;
  natnet::ModelDef model_;
  std::unique_ptr<UdpSocket> command_, data_;  // data_: unicast frames (not multicast)
  std::map<Endpoint, double> clients_;  // unicast client → last heard (wall clock)
  natnet::FrameOfData latest_;
  std::uint64_t rejected_ = 0;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::uint64_t ticks() const;
};

}  // namespace tracetwin::drivers
