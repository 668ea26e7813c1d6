// Scanning the workpiece (thesis §5.2–§5.4): scan poses from the path (eq. 5.1–5.3),
// acquisition with the scanner measured by the tracker (eq. 5.4/5.5), merging later scans into
// the first one's frame. (The scanner's own calibration: hand_eye.hpp.) Devices only through
// hal::.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/depth_correction.hpp"
#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/registration.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/depth_camera.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::core {

/// `pipeline.scan`.
struct ScanParams {
  double standoff_m = 0.55;  ///< `standoff_mm`: scanner to path (Kinect ≈ 50–55 cm, §5.2)
  double max_span_m = 0.30;  ///< `max_span_mm`: the longest stretch of path one scan covers
  /// `max_turn_deg`: the most a stretch's direction may turn, first quarter to last (180: no
  /// limit); a stretch that turns more is cut at its sharpest corner, or its middle. A side
  /// view tilted about the stretch's direction sees the face beyond the edge at the stretch's
  /// ends turned by half the turn: at 25° tilt and a 70° turn, at 70° incidence (see
  /// max_face_incidence_deg), the most that still gives a corner to fit to.
  double max_turn_rad = 70.0 * M_PI / 180.0;
  /// `side_tilt_deg`: each stretch is scanned twice, from N turned ± this about the stretch's
  /// direction, so both faces of an edge are seen (looking straight down at an edge, the side
  /// face is at grazing incidence and the Kinect returns nothing from it). 0: one view along N.
  double side_tilt_rad = 25.0 * M_PI / 180.0;
  /// `max_plane_tilt_deg`: a curved path whose plane is tilted from up by more than this is
  /// viewed as a straight one (from up made perpendicular to it), not along its plane's normal
  /// (90: never).
  double max_plane_tilt_rad = 45.0 * M_PI / 180.0;
  /// `view_search`: a planned view the arm cannot reach is looked for nearby before it is
  /// tilted back (which loses the face beyond the edge): other turns about the optical axis,
  /// the tilt's direction swung about the path's normal, a steeper or shallower tilt, a longer
  /// or shorter stand-off, and the wrist's other solution. Off: only the four turns, then
  /// tilted back.
  bool view_search = true;
  /// `max_face_incidence_deg`: a searched view must see the face beside the path (and the one
  /// the path runs on) within this angle of its normal. The Kinect's axial noise stays near
  /// its frontal value up to about 60-70° and rises steeply beyond (Nguyen et al. 2012,
  /// REFERENCE.md section 2), and a face at incidence θ gets cos θ of the frontal point
  /// density. The planned 25° side view sees a vertical face beside the edge at 65°.
  double max_face_incidence_rad = 70.0 * M_PI / 180.0;
  /// `min_standoff_mm` / `max_standoff_mm`: the stand-offs the search may use. The Kinect v1
  /// measures from about 0.5 m (REFERENCE.md section 2); its axial noise grows with the
  /// square of the range (1.24 mm at 0.55 m, about 2 mm at 0.7 m), so the search prefers
  /// the planned stand-off and looks at most 0.15 m beyond it.
  double min_standoff_m = 0.50;
  double max_standoff_m = 0.70;
  double joint_speed_fraction = 0.3;  ///< `joint_speed_fraction`: the MOVJ to a scan pose
  double settle_s = 0.3;              ///< `settle_s`: wait after the motion before measuring
  double measure_s = 0.2;             ///< `measure_s`: tracker averaging of the scanner pose
  /// `merge_icp`: later scans ICP-aligned to the first (§5.3). Off by default: the scans are
  /// placed by the tracked scanner body, and on the twin every merge ICP slid a view 0.3-4.4 mm
  /// along the few faces it sees (merge_gain and merge_max_move_mm guard it when it is on).
  bool merge_icp = false;
  double merge_max_pair_m = 10e-3;  ///< `merge_max_pair_mm`: pairs farther apart are ignored
  /// `merge_gain`: the merge ICP is applied only when its RMS is below this share of the RMS
  /// as tracked. The tracked scanner poses are already good to about 0.1 mm; a point-to-point
  /// ICP between two noisy scans of a face gains a few per cent of RMS, and on a bare plate
  /// slides the views along it and a tenth of a millimetre off it.
  double merge_gain = 0.8;
  /// `merge_max_move_mm`: nor when it moves the scan's points farther (RMS) than this. The
  /// views' relative error is well under it: tracked bodies scatter < 0.06 mm (`tracetwin
  /// probe tracker`), the refined scanner mount is good to 0.03° / 0.4 mm (test_scanning), 0.03°
  /// being 0.3 mm at 0.55 m. A larger move is a slide along a face that constrains it poorly
  /// (a bare plate leaves two shifts and a turn free).
  double merge_max_move_m = 1e-3;
  /// `max_marker_error_ratio`: a view whose scanner body the tracker fitted with a mean marker
  /// error over this many times the median of the run's views (three or more) is left out:
  /// a marker half hidden or merged with another there moves its centroid, and the body's
  /// pose turns with it, which the stand-off multiplies (0.19° is 1.9 mm at 0.55 m). Over the
  /// 316 views of the scenario library at seeds 1-10 and the table family the ratio stays
  /// within 1.21 but for one view at 2.57 (its pose 1.9 mm off at the stand-off, every other
  /// view under 0.8 mm). 0: off.
  double max_marker_error_ratio = 1.5;
  /// `frames_per_scan`: depth frames averaged per pixel at each scan pose (a pixel counts when
  /// valid in at least half of them). Averaging N frames divides the per-frame part of the
  /// Kinect's noise by √N (its static part stays, REFERENCE.md section 8): fifteen, half a
  /// second at 30 Hz per pose, take its 1.24 mm axial σ at 0.55 m (Nguyen et al., REFERENCE.md
  /// section 2) to 0.32 mm, below the ~0.3-0.5 mm the hand leaves after filtering.
  int frames_per_scan = 15;
  /// `sub_poses` / `sub_pose_spread_mm`: each scan pose taken from this many poses shifted
  /// along the flange's x axis across ± the spread, the frames shared among them, the points of
  /// each placed by its own tracked pose: a depth camera's error that stays while the camera
  /// and the scene stay is drawn anew at each, and the cloud averages them. 1: one pose.
  int sub_poses = 1;
  double sub_pose_spread_m = 10e-3;
  /// `max_added_views`: after the first scans, each stretch of the path with no corner point
  /// near it (the face beyond the edge unseen there, measured from the cloud) gets a side view
  /// of its own, centred on it, up to this many in all; 0: none. A stretch's own view stands
  /// nearer its middle than the view of the whole span, which the arm may reach where the
  /// span's did not. Each costs a motion and frames_per_scan frames.
  int max_added_views = 4;
};

/// The scanner's calibration: the optical frame (x right, y down, z forward) in the frame of
/// the tracked body that carries it (T_TF^S of §5.4 with TF the tracked body).
struct ScannerCalibration {
  std::string body = "scanner";  ///< the tracker's rigid body on the scanner
  Eigen::Isometry3d T_body_scanner = Eigen::Isometry3d::Identity();
  /// The camera's own error (focal length, depth distortion), applied to every frame's points.
  DepthCorrection depth;
};

/// The side views added where the first scans left the face beyond the edge unseen: for each
/// stretch [from, to] (arc length along `path`, m; at most params.max_added_views, longest
/// first), one view centred on it along up made perpendicular to the stretch, tilted by
/// side_tilt toward the side of the path where `surface` has no points near the stretch's
/// middle (the face beside the path was seen, the one beyond it not); both sides when neither
/// or both have. Scanner frames in the tracker frame, as plan_scans gives them.
std::vector<Eigen::Isometry3d> plan_added_views(
    const Points& path, const std::vector<std::pair<double, double>>& stretches,
    const Points& surface, const Eigen::Vector3d& robot_position, const Eigen::Vector3d& up,
    const ScanParams& params);

/// Eq. 5.1–5.2: the scanner target frame (in the tracker frame) for path point `p` with
/// normal `N` (out of the surface): R_b = robot − p, made perpendicular to N; axes
/// (−R_b × N, R_b, −N), origin p + standoff·N. The image's y axis points toward the robot.
/// Throws StageError("scan planning") when R_b is parallel to N.
Eigen::Isometry3d scanner_target(const Eigen::Vector3d& p, const Eigen::Vector3d& N,
                                 const Eigen::Vector3d& robot_position, double standoff_m);

/// Scan targets for a path: the path is cut into stretches of at most max_span (by arc
/// length), one target at each stretch's centre of mass. N is `normal` when given (from a
/// previous scan), else the path's third principal component with the sign of `up` (the robot
/// base's z axis in the tracker frame); a straight path has no third component (its second
/// and third eigenvalues are alike) and uses `up` made perpendicular to the path. Throws
/// StageError("scan planning") for fewer than 2 path points. With side_tilt each stretch gets
/// two targets, N turned ± side_tilt about the stretch's principal direction.
std::vector<Eigen::Isometry3d> plan_scans(const Points& path, const Eigen::Vector3d& robot_position,
                                          const Eigen::Vector3d& up, const ScanParams& params,
                                          const std::optional<Eigen::Vector3d>& normal = {});

/// Eq. 5.3: T_base_flange = T_base_tracker · T_tracker_scanner · (T_flange_scanner)⁻¹.
Eigen::Isometry3d scan_flange_target(const Eigen::Isometry3d& T_base_tracker,
                                     const Eigen::Isometry3d& T_tracker_scanner,
                                     const Eigen::Isometry3d& T_flange_scanner);

/// Where the scanner sits on the flange now, as the tracker sees it: (T_tracker_base ·
/// T_base_flange)⁻¹ · T_tracker_body · T_body_scanner (eq. 5.3 needs it only to aim; the scans
/// themselves use the tracker's measurement, §5.3). Throws StageError("scan") when the body is
/// not tracked.
Eigen::Isometry3d measure_flange_scanner(hal::Robot& robot, hal::Tracker& tracker,
                                         const Eigen::Isometry3d& T_tracker_base,
                                         const ScannerCalibration& calibration);

/// How a scan pose was reached: the view axis's tilt from the robot base's "up" as planned and
/// as used, the turn about the optical axis, and what the view search changed.
struct ScanView {
  double planned_tilt_rad = 0.0;
  double tilt_rad = 0.0;
  double spin_rad = 0.0;
  std::string planned_error;  ///< why the planned view (no turn) was refused, if it was
  double standoff_m = 0.0;    ///< the stand-off used
  /// The view's share of the planned view's sight of the face beside the path (1: as planned;
  /// sin tilt · cos swing against sin planned tilt), and the swing of the tilt's direction
  /// about the path's normal.
  double side_view = 1.0;
  double swing_rad = 0.0;
  double joint_margin_rad = 0.0;  ///< the nearest joint's distance from its limit
  int candidates = 0;             ///< views tried (inverse kinematics asked) for this pose
  bool added = false;  ///< added where the first scans left a stretch unseen (plan_added_views)
};

/// `count` joint positions spread evenly over each joint's range (10-90 % of it; a fixed
/// low-discrepancy sequence, so a search from them finds the same pose every time): seeds for
/// a local inverse kinematics that stalls far from its seed.
std::vector<Eigen::VectorXd> spread_joint_seeds(const Eigen::VectorXd& lower,
                                                const Eigen::VectorXd& upper, int count);

/// Makes every scanner target reachable: a target the arm cannot reach (a wrist limit) is
/// turned about its optical axis (0°, 180°, 90°, 270°: the image's orientation is free); with
/// `view_search`, views near it that see the face beside the path as well or nearly so are
/// tried next, in order of how well they see it and how close their stand-off is to the
/// planned one (see ScanParams::view_search), each with the wrist's two solutions, taking the
/// first reached; then its view axis is tilted
/// halfway and then fully back toward the robot base's "up". The path point stays on the
/// optical axis. `targets` are updated and `flange` gets their flange poses (eq. 5.3). Throws
/// StageError("scan planning") naming a pose none of these reach.
void reachable_scan_poses(const hal::Robot& robot, std::vector<Eigen::Isometry3d>& targets,
                          const Eigen::Isometry3d& T_base_tracker,
                          const Eigen::Isometry3d& T_flange_scanner, const ScanParams& params,
                          std::vector<Eigen::Isometry3d>& flange,
                          std::vector<ScanView>* views = nullptr);

/// One acquired scan.
struct Scan {
  hal::DepthFrame frame;                                             ///< as captured (camera frame)
  Eigen::Isometry3d T_tracker_body = Eigen::Isometry3d::Identity();  ///< measured (T_T^TF)
  double body_marker_error_m = 0.0;  ///< the tracker's mean marker error for the body there
  int body_markers = 0;              ///< markers its pose was fitted from
  Eigen::Isometry3d T_tracker_scanner =
      Eigen::Isometry3d::Identity();  ///< T_tracker_body · T_body_scanner (eq. 5.5)
  Eigen::Isometry3d merge = Eigen::Isometry3d::Identity();  ///< later scans: ICP to the first
  double merge_rms_m = 0.0;          ///< RMS to the first scan with `merge` applied
  double merge_tracked_rms_m = 0.0;  ///< RMS to the first scan as tracked (before the ICP)
  double merge_move_m = 0.0;         ///< RMS displacement of the scan's points under the ICP
  bool merge_applied = false;        ///< the ICP paid for itself (merge_gain) and was applied
  /// Why the view is not in the cloud (leave_out_poorly_tracked); empty when it is.
  std::string left_out;
  Points points;                     ///< in the tracker frame, merge applied
};

/// `frames` depth frames of a still view averaged per pixel (a pixel counts when valid in at
/// least half of them); one frame as it came when frames <= 1. `pose` names the view in errors.
hal::DepthFrame capture_averaged(hal::DepthCamera& camera, int frames, std::size_t pose = 0);

/// Sub-pose j of k (ScanParams::sub_poses): the scan pose shifted this far along the flange's x,
/// evenly across ± the spread (0 for one).
double sub_pose_offset_m(int j, int k, double spread_m);

/// Moves to each flange target (MOVJ), waits settle_s, measures the scanner's body with the
/// tracker (not the robot's belief, §5.3), captures one depth frame and transforms it into the
/// tracker frame. Throws StageError("scan") naming the pose when
/// the body is not tracked there or the frame has no valid pixel.
std::vector<Scan> acquire_scans(hal::Robot& robot, hal::Tracker& tracker, hal::DepthCamera& camera,
                                const std::vector<Eigen::Isometry3d>& flange_targets,
                                const ScannerCalibration& calibration, const ScanParams& params);

/// Marks each scan whose body_marker_error_m exceeds ratio × the median over all `scans`
/// (three or more; ratio > 0) as left out, saying why; returns the indices newly marked.
std::vector<std::size_t> leave_out_poorly_tracked(std::vector<Scan>& scans, double ratio);
/// Whether `scan` would be left out among `scans` and it (the same test).
bool poorly_tracked(const std::vector<Scan>& scans, const Scan& scan, double ratio);

/// §5.3: scans after the first are aligned to it by ICP on their overlap (point to point,
/// pairs within merge_max_pair_m; a scan with fewer than 100 overlapping points is left as
/// measured), then all points are concatenated. Scans left out (Scan::left_out) take no part.
/// `keep`: only the points inside it are concatenated (the box around the path the cloud is
/// cropped to: a frame's other points are most of it, and copying them costs more than the
/// merge), in the same order.
Points merge_scans(std::vector<Scan>& scans, const ScanParams& params,
                   const Eigen::AlignedBox3d* keep = nullptr);

/// The scanner calibration as YAML (`body`, `body_scanner`: {xyz_mm, quat_wxyz}) and back;
/// reading throws hal::ConfigError naming the file, line and field.
std::string scanner_calibration_yaml(const ScannerCalibration& c);
ScannerCalibration read_scanner_calibration(const std::string& file);
/// The same from a section (of a cell calibration file); problems go to its diagnostics.
ScannerCalibration read_scanner_calibration(hal::ConfigSection section);

}  // namespace tracetwin::core
