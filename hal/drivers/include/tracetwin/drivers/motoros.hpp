// The Motoman controller through MotoROS (simple_message over TCP; REFERENCE.md §7), behind
// hal::Robot. The state socket streams ROBOT_STATUS and JOINT_FEEDBACK (read by a thread);
// on the motion socket a trajectory is CHECK_MOTION_READY, START_TRAJ_MODE, then points
// (sequence 0 at time 0 = the current position), each answered by a MOTO_MOTION_REPLY and
// resent while the answer is BUSY, then STOP_TRAJ_MODE. Cartesian moves are planned here on
// the nominal model (hal::plan_tool_motion), as the controller's own MOVL would be, and
// streamed as joint points.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "tracetwin/drivers/net.hpp"
#include "tracetwin/drivers/simple_message.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/motion.hpp"
#include "tracetwin/hal/robot.hpp"

namespace tracetwin::drivers {

struct MotoRosSettings {
  std::string host = "127.0.0.1";                 ///< `host`: the controller
  int motion_port = simple_message::kMotionPort;  ///< `motion_port`
  int state_port = simple_message::kStatePort;    ///< `state_port`
  int group = 0;                                  ///< `group`: control group (0: R1)
  double timeout_s = 5.0;  ///< `timeout_s`: connect, a reply, the first state message; a
                           ///< point answered BUSY this long after it is due
  double point_period_s = 0.04;        ///< `point_period_ms`: streamed points of a planned move
  double busy_retry_s = 0.005;         ///< `busy_retry_ms`: wait before resending a BUSY point
  double settle_tolerance_rad = 2e-4;  ///< `settle_tolerance_mrad`: done within this
  double e_joint_rad = 0.0;            ///< `e_joint_deg`: E held by IK (as in the twin)
  hal::MotionSettings motion;          ///< `control_period_ms`, `linear_accel_mm_s2`,
                                       ///< `rotation_speed_deg_s`: the controller's planning
};
/// Reads `devices.robot` (besides `driver`); calls finish().
MotoRosSettings load_motoros_settings(hal::ConfigSection section);

class MotoRosRobot final : public hal::Robot {
 public:
  explicit MotoRosRobot(const MotoRosSettings& settings);
  ~MotoRosRobot() override;

  /// Opens the state and motion sockets and waits for the first status and feedback.
  void connect() override;
  void disconnect() override;
  void set_servo(bool on) override;
  bool servo_on() const override;

  std::vector<std::string> joint_names() const override { return chain_.joint_names(); }
  Eigen::VectorXd lower_limits_rad() const override { return chain_.lower(); }
  Eigen::VectorXd upper_limits_rad() const override { return chain_.upper(); }
  Eigen::VectorXd max_speed_rad_s() const override { return chain_.max_speed(); }
  hal::JointState joint_state() override;
  Eigen::Isometry3d flange_pose() override;
  Eigen::Isometry3d forward_kinematics(const Eigen::VectorXd& q) const override;
  hal::IkResult inverse_kinematics(const Eigen::Isometry3d& T_base_flange,
                                   const std::optional<Eigen::VectorXd>& seed) const override;

  void start(const hal::ToolPoseTrajectory& trajectory) override;
  /// Sends the first point before returning, so a refused start throws here with the
  /// controller's result and subcode; the rest streams from a thread.
  void start(const hal::JointTrajectory& trajectory) override;
  /// Throws the streaming error (a refused point, a dropped connection) if there was one.
  bool motion_done() override;
  void wait_motion_done() override;

  /// Points answered BUSY and resent (for tests and the run report).
  std::uint64_t busy_retries() const { return busy_; }

 private:
  struct State;
  simple_message::MotionReply request(const simple_message::Message& m, std::int32_t command,
                                      int sequence);
  void command(std::int32_t cmd);
  /// Sends one point, resending while BUSY until timeout_s after the point is due; returns the
  /// final reply.
  simple_message::MotionReply send_point(const simple_message::JointTrajPtFull& p);
  void stream(std::vector<simple_message::JointTrajPtFull> points);
  void join_stream();
  void require_state() const;
  std::string where() const;

  MotoRosSettings settings_;
  hal::SerialChain chain_;
  hal::IkOptions ik_;
  std::unique_ptr<TcpStream> motion_, state_sock_;
  std::shared_ptr<State> state_;
  std::thread state_thread_, stream_thread_;
  std::atomic<bool> streaming_{false};
  std::mutex error_mutex_;
  std::string stream_error_;
  Eigen::VectorXd last_target_;
  bool traj_mode_ = false;
  double planned_s_ = 0.0;
  double stream_start_wall_ = 0.0;  ///< wall time the trajectory's first point was sent
  std::atomic<std::uint64_t> busy_{0};
  int ctrl_sequence_ = 0;
};

}  // namespace tracetwin::drivers
