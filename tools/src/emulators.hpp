// The twin behind the real drivers' protocols: a MotoROS controller and an OptiTrack NatNet
// server backed by the simulated cell, for loopback tests and `tracetwin serve`. They run
// in one loop on one simulated world, so the tracker sees the robot that the controller moves.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tracetwin/drivers/natnet.hpp"
#include "tracetwin/drivers/net.hpp"
#include "tracetwin/drivers/simple_message.hpp"
#include "tracetwin/sim/sim_robot.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::tools {

struct MotoRosEmulatorSettings {
  std::string bind = "127.0.0.1";
  int motion_port = drivers::simple_message::kMotionPort;
  int state_port = drivers::simple_message::kStatePort;
  std::size_t queue_size = 10;   ///< points ahead of the robot before BUSY
  double state_period_s = 0.02;  ///< ROBOT_STATUS + JOINT_FEEDBACK period (simulated time)
  /// Test hook: close the motion connection after this many accepted points (-1: never).
  int drop_after_points = -1;
  /// MotoROS's own limits (MAX_STATE_CONNECTIONS 4, MAX_MOTION_CONNECTIONS 1 in its
  /// ParameterExtraction/Controller.h): a connection beyond them is closed at once, and a
  /// second motion client while one is connected is not accepted.
  std::size_t max_state_clients = 4;
  /// A state client whose unsent state exceeds this reads nothing and is dropped; sends never
  /// wait, so it cannot slow the others (about 6 s of state at 50 Hz).
  std::size_t max_state_backlog_bytes = 64 * 1024;
  /// SO_SNDBUF of each state connection (0: the system's).
  int state_send_buffer_bytes = 0;
};

/// A Motoman controller running MotoROS, enforcing its rules on the simulated robot: motion
/// only in trajectory mode with the servos on, point 0 at time 0 at the current position
/// (else INVALID 3011), sequence numbers in order (3005), time and positions present (3015),
/// joint limits (3012) and speeds (3013); a full queue answers BUSY; a dropped motion
/// connection stops the robot.
class MotoRosEmulator {
 public:
  MotoRosEmulator(std::shared_ptr<sim::World> world, sim::SimRobot& robot,
                  const MotoRosEmulatorSettings& settings);
  /// Accepts connections, answers the motion messages waiting, streams the state when due.
  /// Call after each advance of the world.
  void step();
  int motion_port() const { return motion_listener_.local_port(); }
  int state_port() const { return state_listener_.local_port(); }

  std::uint64_t busy_replies = 0, points_accepted = 0, refusals = 0, drops = 0;
  std::uint64_t connections_refused = 0;    ///< closed at once: beyond the limits above
  std::uint64_t state_clients_dropped = 0;  ///< that read nothing, or closed
  std::size_t state_clients() const { return state_clients_.size(); }
  bool motion_client() const { return motion_.has_value(); }
  std::int32_t last_refusal_subcode = 0;
  std::string last_drop;  ///< why the motion connection last went

 private:
  void handle(const drivers::simple_message::Message& m);
  void reply(std::int32_t command, std::int32_t sequence, std::int32_t result,
             std::int32_t subcode);
  void send_state();
  void drop_motion(const char* why);

  std::shared_ptr<sim::World> world_;
  sim::SimRobot& robot_;
  MotoRosEmulatorSettings settings_;
  drivers::TcpListener motion_listener_, state_listener_;
  std::optional<drivers::TcpStream> motion_;
  struct StateClient {
    drivers::TcpStream stream;
    std::vector<std::uint8_t> backlog;  // state not yet taken by the socket
  };
  std::vector<StateClient> state_clients_;
  std::vector<std::uint8_t> inbox_;
  bool traj_mode_ = false;
  int expected_sequence_ = 0;
  std::deque<double> queue_;  // simulated times at which the queued points are reached
  double next_state_ = 0.0;
};

struct LoadedScenario;

struct ServeOptions {
  bool natnet = false, motoros = false;
  int natnet_port = drivers::natnet::kCommandPort;
  int motion_port = drivers::simple_message::kMotionPort;
  int state_port = drivers::simple_message::kStatePort;
  std::string natnet_version = "4.1";
  bool multicast = false;
  bool left_handed = false;
  double speed = 1.0;      ///< simulated seconds per wall second (0: as fast as possible)
  double seconds = 0.0;    ///< stop after this much simulated time (0: run until killed)
  std::string ready_file;  ///< written once the sockets listen (for scripts and tests)
};

/// Runs the emulators on the scenario's twin. The operator demonstrates the task when a NatNet
/// client sends Motive's "StartRecording" (frames carry the recording bit until the
/// demonstration ends). The work object stays where the cell puts it (moving it mid-run,
/// `cell.work_pose_after_programming`, is the in-process twin's only). Returns the exit code.
int serve(const LoadedScenario& scenario, const ServeOptions& options);

}  // namespace tracetwin::tools
