// Serial-chain kinematics of a revolute arm, as a controller computes it from nominal
// parameters. Shared by the simulated robot and the real robot driver (both report and plan
// poses with the controller's nominal model).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace tracetwin::hal {

/// One revolute joint: the child frame sits at `origin` (xyz in the parent frame, no
/// rotation, as in the IA20's URDF where every rpy is zero) and turns about `axis`.
struct RevoluteJoint {
  std::string name;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, in the child frame
  double lower_rad = 0.0;
  double upper_rad = 0.0;
  double max_speed_rad_s = 0.0;
};

struct IkOptions {
  /// Joints held at a fixed value (index, angle): the IA20's controller API drives 6 of its 7
  /// joints (thesis §2.3), so E is held by default.
  std::vector<std::pair<int, double>> held;
  int max_iterations = 100;
  double position_tolerance_m = 1e-9;
  double rotation_tolerance_rad = 1e-9;
  double damping = 1e-3;  ///< damped least squares λ (metres-equivalent)
  /// Null-space motion toward the joint-range centres when the chain is redundant (nothing
  /// held); 0 disables it.
  double null_space_gain = 0.0;
  bool wrapped = false;  ///< internal: this attempt is already the full-turn retry
};

struct IkSolution {
  bool ok = false;
  Eigen::VectorXd q;
  std::string error;  ///< why not: "beyond reach", "joint B at its limit", "singular", ...
  double position_error_m = 0.0;
  double rotation_error_rad = 0.0;
  int iterations = 0;
};

class SerialChain {
 public:
  SerialChain() = default;
  /// `T_base_root`: the chain's root (first joint's parent) in the base frame;
  /// `T_last_flange`: the flange in the last joint's frame.
  SerialChain(std::vector<RevoluteJoint> joints, const Eigen::Isometry3d& T_base_root,
              const Eigen::Isometry3d& T_last_flange);

  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<RevoluteJoint>& joints() const { return joints_; }
  std::vector<std::string> joint_names() const;
  Eigen::VectorXd lower() const;
  Eigen::VectorXd upper() const;
  Eigen::VectorXd max_speed() const;
  const Eigen::Isometry3d& base_to_root() const { return T_base_root_; }
  const Eigen::Isometry3d& last_to_flange() const { return T_last_flange_; }

  /// T_base_flange for joint positions q.
  Eigen::Isometry3d forward(const Eigen::VectorXd& q) const;
  /// Frames of every joint (T_base_joint_i, after its rotation) and the flange.
  std::vector<Eigen::Isometry3d> frames(const Eigen::VectorXd& q) const;
  /// Geometric Jacobian of the flange (rows: linear velocity, angular velocity, base frame).
  Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(const Eigen::VectorXd& q) const;

  /// Damped-least-squares inverse kinematics from `seed`, joint limits enforced.
  IkSolution inverse(const Eigen::Isometry3d& T_base_flange, const Eigen::VectorXd& seed,
                     const IkOptions& options) const;

  /// Distance from the first joint's origin to the wrist centre it can reach at most
  /// (sum of link lengths after it), for the reach check.
  double reach_m() const;

 private:
  std::vector<RevoluteJoint> joints_;
  Eigen::Isometry3d T_base_root_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_last_flange_ = Eigen::Isometry3d::Identity();
};

/// The Motoman IA20 (SIA20D kinematics, REFERENCE.md §1): joints S L E U R B T, limits
/// floored as the controller's, the flange `tool0` (link_t turned −π about z), in the
/// controller's robot frame `base`, 0.41 m above base_link where S and L intersect.
SerialChain ia20_nominal();
/// Height of the robot frame `base` above base_link, m.
constexpr double kIa20BaseHeight = 0.41;

/// Pose error (position, rotation angle) between two poses.
double position_distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double rotation_distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace tracetwin::hal
