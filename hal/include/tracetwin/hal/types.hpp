// Plain data exchanged with devices. Frames and units follow DESIGN.md:
// SI units (m, rad, s); T_A_B is the pose of frame B in frame A (maps B coordinates to A).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace tracetwin::hal {

/// One rigid body as the tracker reports it in one frame.
/// `pose` is T_tracker_body: the body's frame in the tracker's (global) frame.
/// When `valid` is false the body was not found in that frame; `pose` is then identity and
/// must not be used. Lost tracking is never encoded as NaN.
struct RigidBodySample {
  int id = -1;          ///< device id of the body (NatNet streaming id, or sim index)
  std::string name;     ///< configured name: "pen", "tool", "scanner", "work"
  double time_s = 0.0;  ///< device time of the frame, seconds
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< T_tracker_body, metres
  bool valid = false;                ///< tracking valid flag (NatNet params bit 0)
  double mean_marker_error_m = 0.0;  ///< mean distance of measured markers to the model, m
  int markers_used = 0;              ///< how many markers the pose was fitted from
};

/// All rigid bodies of one tracker frame.
struct TrackerFrame {
  std::uint64_t frame_number = 0;
  double time_s = 0.0;  ///< device time, seconds
  /// The tracking system is recording a take (NatNet frame params bit 0; the twin's operator
  /// demonstrating). A pipeline without another end-of-demonstration signal teaches while set.
  bool recording = false;
  std::vector<RigidBodySample> bodies;

  /// The sample of the body called `name`; throws std::out_of_range naming it if absent.
  const RigidBodySample& body(const std::string& name) const;
};

/// Pinhole intrinsics of a depth camera. Pixel (u, v) has its centre at integer coordinates,
/// u to the right, v down; the camera frame is x right, y down, z forward (optical axis).
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 580.0;  ///< focal length in pixels (REFERENCE.md §2: Kinect v1 ≈ 580 px)
  double fy = 580.0;
  double cx = 319.5;  ///< principal point, pixels
  double cy = 239.5;
  double min_depth_m = 0.5;  ///< closer than this is invalid (Kinect v1 range gate)
  double max_depth_m = 4.5;  ///< farther than this is invalid

  /// The camera-frame point at pixel (u, v) with depth z along the optical axis.
  Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
  /// The pixel coordinates of a camera-frame point (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
};

/// One depth image. Row-major, row 0 at the top. Invalid pixels have valid[i] == 0, and then
/// depth_m[i] == 0 and depth_mm[i] == 0. Depth is along the optical axis (z), not the ray.
struct DepthFrame {
  double time_s = 0.0;
  CameraIntrinsics intrinsics;
  std::vector<float> depth_m;           ///< metres, width*height
  std::vector<std::uint16_t> depth_mm;  ///< millimetres, 0 = invalid
  std::vector<std::uint16_t> raw;       ///< Kinect 11-bit raw disparity (2047 = invalid); empty
                                        ///< when the device does not provide it
  std::vector<std::uint8_t> valid;      ///< 1 = valid
  /// Valid pixels as points in the camera (scanner) frame, metres, in row-major pixel order.
  std::vector<Eigen::Vector3d> points;
  std::vector<int> point_pixel;  ///< pixel index (v*width+u) of each point

  std::size_t pixel_count() const {
    return static_cast<std::size_t>(intrinsics.width) * static_cast<std::size_t>(intrinsics.height);
  }
  /// Fill depth_mm, points and point_pixel from depth_m and valid.
  void derive_from_depth_m();
};

/// Joint positions as the controller reports them, in controller order (S L E U R B T for the
/// IA20).
struct JointState {
  double time_s = 0.0;
  std::vector<std::string> names;
  Eigen::VectorXd position_rad;
  Eigen::VectorXd velocity_rad_s;
};

/// How the robot moves between two targets.
enum class MotionType {
  Joint,   ///< MOVJ: joint-interpolated
  Linear,  ///< MOVL: the TCP on a straight line
};

/// One Cartesian target: the flange pose in the robot base frame, T_base_flange.
struct ToolPoseWaypoint {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< T_base_flange
  MotionType motion = MotionType::Linear;
  double speed_m_s = 0.05;            ///< TCP speed of a Linear move, m/s
  double joint_speed_fraction = 0.2;  ///< a Joint move's peak speed as a fraction (0, 1] of
                                      ///< each joint's maximum speed
};
using ToolPoseTrajectory = std::vector<ToolPoseWaypoint>;

/// One joint-space target reached `time_from_start_s` after the trajectory starts.
struct JointWaypoint {
  double time_from_start_s = 0.0;
  Eigen::VectorXd position_rad;
};
using JointTrajectory = std::vector<JointWaypoint>;

}  // namespace tracetwin::hal
