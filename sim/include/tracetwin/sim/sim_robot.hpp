// The simulated Motoman IA20 behind hal::Robot.
//
// Two kinematic models: the *nominal* one (hal::ia20_nominal(), what the controller believes:
// IK, reported poses) and the *actual* one, the MuJoCo arm built with the scenario's kinematic
// errors (link offsets and joint zero offsets), which is where the tool really goes. Motions
// are planned on the nominal model at the controller's interpolation period and executed by
// the position servos in MuJoCo physics, with the controller's gravity and velocity
// feed-forward and a small vibration while moving (thesis Table 8.1).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct SimRobotSettings {
  double link_sigma_m = 0.5e-3;  ///< `kinematic_errors.link_sigma_mm` (per axis)
  double joint_zero_sigma_rad = 0.05 * M_PI / 180.0;  ///< `kinematic_errors.joint_zero_sigma_deg`
  double e_joint_rad = 0.0;  ///< `e_joint_deg`: E held here by IK (thesis §2.3)
  /// `redundancy`: "hold_e" (the controller API's 6 of 7 joints, default) or "null_space"
  /// (all 7 joints, the redundancy used to stay near the joint-range centres).
  bool null_space = false;
  double control_period_s = 0.004;                    ///< `control_period_ms`: interpolation period
  double linear_accel_m_s2 = 0.5;                     ///< `linear_accel_mm_s2`: MOVL ramp
  double rotation_speed_rad_s = 60.0 * M_PI / 180.0;  ///< `rotation_speed_deg_s` in MOVL
  double vibration_rad = 4.3e-4;       ///< `vibration_mrad`: joint vibration while moving
  double settle_tolerance_rad = 2e-5;  ///< `settle_tolerance_mrad`: done when within this
  /// `servo.velocity_feedforward`: the share of the servo's velocity term the controller feeds
  /// forward (1: a moving setpoint is followed without lag; less lags by
  /// (1 - share)·kv/kp·q̇ per joint).
  double velocity_feedforward = 1.0;
  /// `servo.stiffness_knm_rad`: each joint's transmission stiffness (S L E U R B T; 0: rigid).
  /// The encoder reaches its setpoint, the link behind the gear sags by the torque it holds
  /// over this stiffness: a pose-dependent error the controller cannot see.
  Eigen::VectorXd stiffness_nm_rad = Eigen::VectorXd::Zero(7);
};
/// Reads the robot section (`devices.robot` keys besides `driver`); calls finish().
SimRobotSettings load_sim_robot_settings(hal::ConfigSection section);

class SimRobot final : public hal::Robot {
 public:
  /// Applies the kinematic errors (drawn from the world's "robot" stream) to the world's model.
  SimRobot(std::shared_ptr<World> world, const SimRobotSettings& settings);
  ~SimRobot() override;

  void connect() override { connected_ = true; }
  void disconnect() override { connected_ = false; }
  void set_servo(bool on) override;
  bool servo_on() const override { return servo_on_; }

  std::vector<std::string> joint_names() const override { return nominal_.joint_names(); }
  Eigen::VectorXd lower_limits_rad() const override { return nominal_.lower(); }
  Eigen::VectorXd upper_limits_rad() const override { return nominal_.upper(); }
  Eigen::VectorXd max_speed_rad_s() const override { return nominal_.max_speed(); }

  hal::JointState joint_state() override;
  Eigen::Isometry3d flange_pose() override;
  Eigen::Isometry3d forward_kinematics(const Eigen::VectorXd& q) const override;
  hal::IkResult inverse_kinematics(const Eigen::Isometry3d& T_base_flange,
                                   const std::optional<Eigen::VectorXd>& seed) const override;

  void start(const hal::ToolPoseTrajectory& trajectory) override;
  void start(const hal::JointTrajectory& trajectory) override;
  bool motion_done() override;
  void wait_motion_done() override;

  /// Streaming, as a controller's trajectory queue takes points (the MotoROS emulator): each
  /// point appends a joint-linear segment reaching `wp.position_rad` `wp.time_from_start_s`
  /// after the stream began (the first point, at time 0, must be the current setpoint). When
  /// the queue has run dry the next segment starts from where the robot waits, now. Throws
  /// std::runtime_error for a joint limit, a speed above a joint's top speed, times that do
  /// not increase, or a first point away from the current position.
  void stream(const hal::JointWaypoint& wp);
  /// Seconds of streamed motion not yet executed (0 when idle).
  double stream_time_left() const;
  /// Stops now: the current setpoint is held and the rest of the plan dropped.
  void stop();

  /// The controller's nominal model.
  const hal::SerialChain& nominal() const { return nominal_; }
  /// The actual flange pose for joint positions q (the MuJoCo arm with its errors), in the
  /// robot frame `base`. Ground truth: for tests, probes and the evaluator only.
  Eigen::Isometry3d actual_flange_pose(const Eigen::VectorXd& q) const;
  /// The actual TCP (site `tcp`) for q, in `base`.
  Eigen::Isometry3d actual_tcp_pose(const Eigen::VectorXd& q) const;
  /// Flange → TCP of the model's tool (nominal tool calibration).
  const Eigen::Isometry3d& flange_to_tcp() const { return T_flange_tcp_; }
  /// T_world_base: where the robot frame `base` stands in the world.
  Eigen::Isometry3d T_world_base() const;
  /// Seconds of the current plan (0 when idle).
  double planned_duration() const;

 private:
  struct Plan;
  void hook(World& w);
  Eigen::VectorXd measured_q() const;
  /// ": the arm is blocked: <body/geom> touches <body/geom>" for up to three contacts between
  /// the arm and something else, or empty.
  std::string blocking_contacts() const;
  void require_ready(const char* what) const;
  void begin(std::shared_ptr<Plan> plan);

  std::shared_ptr<World> world_;
  SimRobotSettings settings_;
  hal::SerialChain nominal_;
  hal::IkOptions ik_;
  std::vector<int> qpos_adr_, dof_adr_, actuators_;
  Eigen::VectorXd kv_;  // servo velocity gains, for the velocity feed-forward
  Eigen::VectorXd sag_ = Eigen::VectorXd::Zero(7);  // link behind encoder (transmission), rad
  int base_site_ = -1, tool0_site_ = -1, tcp_site_ = -1;
  Eigen::Isometry3d T_flange_tcp_ = Eigen::Isometry3d::Identity();
  mjData_* scratch_ = nullptr;  // for actual FK at arbitrary q
  bool connected_ = false;
  bool servo_on_ = true;
  Eigen::VectorXd hold_;  // setpoint when no plan runs
  std::shared_ptr<Plan> plan_;
  double stream_t_ = -1.0;  // time_from_start of the last streamed point; < 0: no stream
  std::mt19937_64 rng_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);  // guards the world hook
  Eigen::MatrixXd vib_freq_, vib_phase_;
};

}  // namespace tracetwin::sim
