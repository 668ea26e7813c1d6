// From target frames to robot motion (thesis §7): the frame chain with the moved-work-object
// compensation and the local correction (eq. 7.1, 7.4), robot–tracker calibration
// (AX = YB), program generation through hal::Robot's nominal model, export as a Yaskawa
// INFORM job and CSV, and the local improvement of absolute position from a test run (§7.2).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::core {

/// The transforms of eq. 7.4 (DESIGN.md notation: T_A_B is B in A).
struct ExecutionFrames {
  Eigen::Isometry3d T_base_tracker = Eigen::Isometry3d::Identity();  ///< T_RB^T, calibration
  Eigen::Isometry3d T_flange_tcp = Eigen::Isometry3d::Identity();    ///< T_TF^TCP0, tool
  Eigen::Isometry3d T_tcp1_tcp0 = Eigen::Isometry3d::Identity();     ///< teaching vs working tool
  Eigen::Isometry3d T_calib = Eigen::Isometry3d::Identity();         ///< local correction
  Eigen::Isometry3d T_tracker_work_teach = Eigen::Isometry3d::Identity();  ///< T_T^Wold
  Eigen::Isometry3d T_tracker_work_now = Eigen::Isometry3d::Identity();    ///< T_T^Wnew
};

/// Eq. 7.4: T_base_flange = T_base_tracker · T_calib · T_T^Wnew · (T_T^Wold)⁻¹ · T_tracker_tcp1
/// · T_tcp1_tcp0 · T_flange_tcp⁻¹, for a target frame (TCP1 in the tracker frame).
Eigen::Isometry3d flange_target(const ExecutionFrames& f, const Eigen::Isometry3d& T_tracker_tcp);
std::vector<Eigen::Isometry3d> flange_targets(const ExecutionFrames& f,
                                              const std::vector<Eigen::Isometry3d>& targets);

/// Robot–tracker calibration: for robot poses A_i = T_base_flange (the controller's) and the
/// tracker's measurements B_i = T_tracker_markers of the tool's marker body, solve
/// Y·A_i·X = B_i for Y = T_tracker_base and X = T_flange_markers: a closed form (hand–eye
/// AX = XB on relative motions, rotation from the motions' rotation axes, then translations by
/// least squares) refined by Gauss–Newton on all poses.
struct RobotTrackerCalibration {
  Eigen::Isometry3d T_tracker_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_flange_markers = Eigen::Isometry3d::Identity();
  std::vector<double> position_residuals_m;  ///< |Y A_i X − B_i| per pose
  std::vector<double> rotation_residuals_rad;
  double rms_position_m = 0.0, max_position_m = 0.0;
  double rms_rotation_rad = 0.0, max_rotation_rad = 0.0;
};
/// The largest RMS position residual of a robot–tracker calibration that a working cell can
/// leave: the residual of Y·A·X = B is the robot's absolute position error over the poses plus
/// the tracker's noise, and an uncalibrated industrial robot is within 1–5 mm over its
/// workspace (thesis §3.4; REFERENCE.md §8). More means a wrong body, a tracker that moved,
/// or damaged data.
constexpr double kCalibrationMaxRms = 5e-3;
/// Throws StageError("robot calibration") naming the residual and the bound when
/// c.rms_position_m > max_rms_m or any residual is not finite.
void check_calibration_residual(const RobotTrackerCalibration& c, double max_rms_m);
/// Throws StageError("robot calibration") with fewer than 3 poses or degenerate motions.
RobotTrackerCalibration calibrate_robot_tracker(const std::vector<Eigen::Isometry3d>& A,
                                                const std::vector<Eigen::Isometry3d>& B);

/// The calibration as a YAML document (`tracker_base`, `flange_markers`: {xyz_mm, quat_wxyz};
/// residuals in mm/deg) and back. read_robot_calibration throws hal::ConfigError naming the
/// file, line and field.
std::string robot_calibration_yaml(const RobotTrackerCalibration& c);
RobotTrackerCalibration read_robot_calibration(const std::string& file);
/// The same from a section (of a cell calibration file); problems go to its diagnostics.
RobotTrackerCalibration read_robot_calibration(hal::ConfigSection section);

/// Flange poses for the calibration run: `n` reachable poses around `T_base_center` (a
/// flange pose), spread ±`spread_m` in position and tilted up to `tilt_rad` in varied
/// directions, deterministic for a seed. Throws StageError("robot calibration") when fewer
/// than n reachable poses are found.
std::vector<Eigen::Isometry3d> plan_calibration_poses(const hal::Robot& robot,
                                                      const Eigen::Isometry3d& T_base_center, int n,
                                                      double spread_m, double tilt_rad,
                                                      std::uint64_t seed);

/// Moves through the poses (MOVJ), and at each measures the robot's flange pose (the
/// controller's belief) and the tracker's `body` (averaged over `measure_s`). Poses where the
/// body is not tracked are skipped and counted.
struct CalibrationRecording {
  std::vector<Eigen::Isometry3d> A;  ///< T_base_flange
  std::vector<Eigen::Isometry3d> B;  ///< T_tracker_body
  int skipped = 0;
};
CalibrationRecording record_calibration(hal::Robot& robot, hal::Tracker& tracker,
                                        const std::vector<Eigen::Isometry3d>& poses,
                                        const std::string& body, double measure_s);

/// Back to the joint configuration `q_home` in joint space at a fifth of top speed: the very one
/// the robot left (an IK of that pose from where it is now may pick another wrist or elbow).
void return_to(hal::Robot& robot, const Eigen::VectorXd& q_home);

/// The whole calibration run from where the robot stands: `n` poses planned around its current
/// flange pose (plan_calibration_poses), recorded (record_calibration, 0.25 s per pose),
/// solved (calibrate_robot_tracker), and a MOVJ back to the start.
/// Throws StageError("robot calibration") when the residual's RMS exceeds max_rms_m (or is
/// not finite), before anything uses the result.
RobotTrackerCalibration calibrate_robot_in_place(hal::Robot& robot, hal::Tracker& tracker,
                                                 const std::string& body, int n, double spread_m,
                                                 double tilt_rad, std::uint64_t seed,
                                                 double max_rms_m = kCalibrationMaxRms);

/// Program generation (`pipeline.program`).
struct ProgramParams {
  double speed_m_s = 0.02;            ///< `speed_mm_s`: TCP speed of the linear moves
  double approach_m = 0.05;           ///< `approach_mm`: approach/retreat along −tool z (0: none)
  double joint_speed_fraction = 0.1;  ///< `joint_speed_fraction`: the approach MOVJ
  /// `joint_speed_margin`: a linear move whose joints would need more than this share of
  /// their top speed at speed_mm_s (near a wrist singularity) is given a lower speed.
  double joint_speed_margin = 0.8;
};

struct ProgramPoint {
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();  ///< T_base_flange
  Eigen::VectorXd q;                                         ///< joint target, rad
  hal::MotionType motion = hal::MotionType::Linear;
  double speed_m_s = 0.0;
  double joint_speed_fraction = 0.0;
};

struct RobotProgram {
  std::string name = "TRACETWIN";
  std::vector<std::string> joint_names;
  std::vector<ProgramPoint> points;
  std::size_t slowed_points = 0;  ///< linear moves given less than speed_mm_s (joint speed)
  double min_speed_m_s = 0.0;     ///< the lowest linear speed in the program
  hal::ToolPoseTrajectory trajectory() const;
};

/// IK for every flange target (each seeded by the previous solution), with approach and
/// retreat. A linear move's speed is lowered where its joint change over its length would
/// need more than joint_speed_margin of a joint's top speed (the controller would refuse it). Every
/// unreachable target is reported, by index, with the reason; then StageError("program") is thrown
/// listing them all, before anything moves.
RobotProgram make_program(const std::vector<Eigen::Isometry3d>& flange_targets,
                          const hal::Robot& robot, const ProgramParams& params);

/// Paces `program` like `reference` (a program over the same targets, offset or corrected):
/// each linear move goes no faster than the reference's same move. A servo's path error grows
/// with speed (lag, and where the joints move fast, off the path), so a correction measured on
/// the reference's run holds on this one only at the reference's pace. Returns the moves slowed;
/// `faster` gets the moves where this program is already the slower one (its own joint limit).
/// Programs of different lengths are left as they are (returns 0).
int pace_like(RobotProgram& program, const RobotProgram& reference, int* faster = nullptr);

/// The largest turn of the tool between two consecutive target frames, and the first of the
/// two (0 and 0 for fewer than two frames).
struct TargetTurn {
  double angle_rad = 0.0;
  std::size_t at = 0;
};
TargetTurn largest_target_turn(const std::vector<Eigen::Isometry3d>& targets);

/// A Yaskawa INFORM job (.JBI) with Cartesian positions in the robot frame (mm, deg; Rx Ry Rz
/// fixed angles about x, y, z) and MOVJ/MOVL instructions. `date` as YYYY/MM/DD HH:MM.
std::string to_jbi(const RobotProgram& program, const std::string& date);
/// CSV: index, motion, speed, flange x y z (mm) qw qx qy qz, joints (rad).
std::string to_csv(const RobotProgram& program);

/// Local improvement of absolute position (§7.2): the transform that best aligns the executed
/// path (recorded by the tracker) with the desired one, by ICP against the desired polyline
/// (Besl–McKay, closest points, SVD). T_calib = result: T_calib·executed ≈ desired. Trimmed:
/// recorded points farther than 3× the median distance (tracker outliers) are left out of
/// each step, and counted.
struct PathAlignment {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double rms_before_m = 0.0, rms_after_m = 0.0;  ///< over the points kept
  int iterations = 0;
  std::size_t outliers = 0;  ///< recorded points left out in the last step
};
/// Throws StageError("local calibration") for fewer than 3 executed points or an empty
/// desired path.
PathAlignment align_paths(const Points& executed, const Points& desired, int max_iterations = 50);

/// Rodrigues alignment of a straight run (thesis §6.4, §7.2): the smallest rotation that
/// turns the executed line's direction into the desired one, about the executed points'
/// centroid, then the shift across the line that puts it on the desired line (a shift along a
/// line, or a turn about it, cannot be seen from points on it and is left at zero).
PathAlignment align_line(const Points& executed, const Points& desired);

/// Local correction per segment of the desired path (segments end at `breaks`, indices into
/// `desired`): each recorded point goes to the segment it is nearest to; straight segments are
/// aligned with align_line, others with align_paths; each desired point gets its segment's
/// transform (a break point the earlier one's). One rigid T_calib is right only locally
/// (§7.2); per segment it follows the robot's error field along a longer path.
std::vector<Eigen::Isometry3d> align_path_segments(const Points& executed, const Points& desired,
                                                   const std::vector<std::size_t>& breaks);

/// Local correction that follows the error field continuously: for each desired point, the
/// mean offset between the recorded points and their closest desired points within ±window_m
/// of arc length around it; the correction shifts that point's target by minus that offset.
/// A generalisation of §7.2's one rigid T_calib (equal to it when the error is a translation),
/// for paths longer than the error field is rigid over. Returns one transform per point.
/// A path's shape shows no error along it; `anchors` (desired index, where the tool was
/// measured at rest there — the test run starts and ends at rest) give the along-path error,
/// interpolated between them by arc length.
struct RestAnchor {
  std::size_t index = 0;
  Eigen::Vector3d measured = Eigen::Vector3d::Zero();
};
/// `windows_m`, when given, holds each desired point's own ± window (correction_windows).
std::vector<Eigen::Isometry3d> local_corrections(const Points& executed, const Points& desired,
                                                 double window_m,
                                                 const std::vector<RestAnchor>& anchors = {},
                                                 const std::vector<double>& windows_m = {});

/// Each desired point's correction window: `window_m`, narrowed where the robot's joints turn
/// fast along the path (`joints[i]` at desired point i). The error the correction measures is
/// the arm's, a function of its joints; a window averages it over its span, which is exact to
/// first order (the span is symmetric) and off by about |e|·φ²/8 for an error e turning by φ
/// across it: φ of `max_turn_rad` (any one joint, end to end) keeps that below a tenth of a
/// millimetre for the 1-2 mm an uncorrected arm is off. Through a wrist singularity R and T
/// swing by 100° and more within a few centimetres; there the window shrinks, to no less than
/// `min_window_m`. Throws StageError when the sizes differ.
std::vector<double> correction_windows(const Points& desired,
                                       const std::vector<Eigen::VectorXd>& joints, double window_m,
                                       double max_turn_rad, double min_window_m);

}  // namespace tracetwin::core
