// The simulated cell: one mjModel/mjData shared by every simulated device, a simulated clock
// that advances only when a device call waits, and seeded randomness.
// MuJoCo headers stay in the .cpp files; mjModel/mjData are only forward-declared here.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

struct mjModel_;
struct mjData_;

namespace tracetwin::sim {

struct WorldConfig {
  std::string cell_model;  ///< path of the cell MJCF (models/cell.xml)
  std::string workpiece;   ///< path of the workpiece MJCF, included as workpiece.xml (empty:
                           ///< the model includes none)
  Eigen::Isometry3d T_world_work = Eigen::Isometry3d::Identity();  ///< platform pose; identity
                                                                   ///< keeps the model's
  bool keep_model_work_pose = true;  ///< true: leave the platform where the MJCF puts it
  std::uint64_t seed = 1;
};

/// How the real depth camera departs from its data sheet (the twin's truth; cell.errors.kinect):
/// the device reports the nominal intrinsics, the image is formed with these.
struct DepthCameraTruth {
  double focal_scale = 0.0;  ///< true f = nominal f · (1 + focal_scale)
  Eigen::Vector2d principal_px = Eigen::Vector2d::Zero();  ///< true (cx, cy) − nominal
  /// The static depth distortion's size at 0.6 m in an image corner (it is a fixed disparity
  /// error per pixel, so in depth it grows with z²), metres.
  double distortion_m = 0.0;
};

class World {
 public:
  /// Loads the cell with the workpiece; throws std::runtime_error naming the file and MuJoCo's
  /// message when the model does not load.
  explicit World(const WorldConfig& config);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  mjModel_* model() { return model_; }
  const mjModel_* model() const { return model_; }
  mjData_* data() { return data_; }
  const mjData_* data() const { return data_; }
  const WorldConfig& config() const { return config_; }

  /// Simulated time, s.
  double time() const;
  double timestep() const;
  /// One physics step. Hooks run between MuJoCo's position/velocity stage and its
  /// acceleration stage, so controllers see the current bias forces (gravity, Coriolis).
  void step();
  /// Steps until time() >= t (nothing happens if t is in the past).
  void advance_to(double t);
  void advance(double dt) { advance_to(time() + dt); }
  /// Recomputes positions (mj_forward) without advancing time, after a direct state change.
  void forward();

  using Hook = std::function<void(World&)>;
  /// Registers a controller called before every physics step's acceleration stage.
  void add_hook(Hook hook) { hooks_.push_back(std::move(hook)); }

  /// A generator for one named stream, seeded from the scenario seed and the name, so each
  /// device's draws do not depend on what the others draw.
  std::mt19937_64 rng(const std::string& stream) const;

  /// Ids by name; throw std::invalid_argument naming the object and the model file.
  int body_id(const std::string& name) const;
  int site_id(const std::string& name) const;
  int geom_id(const std::string& name) const;
  int camera_id(const std::string& name) const;
  int joint_id(const std::string& name) const;
  int actuator_id(const std::string& name) const;

  /// A site's position in its body's frame (the model's, or as moved), and moving it there:
  /// how the twin's truth departs from a drawing (e.g. the pen's real tip).
  Eigen::Vector3d site_offset(int site) const;
  void set_site_offset(int site, const Eigen::Vector3d& position_in_body);
  /// A camera's pose in its body's frame with the hal convention (x right, y down, z forward),
  /// and moving it there (e.g. the Kinect's real optical frame against its mount drawing).
  Eigen::Isometry3d camera_offset(int camera) const;
  void set_camera_offset(int camera, const Eigen::Isometry3d& T_body_camera);

  /// The RMS 3D error over the tracked volume that the tracker's wand calibration leaves
  /// (cell.errors.tracker_calibration_mm): the simulated tracker triangulates with camera
  /// poses off by that much (sim_tracker.hpp).
  double tracker_calibration_rms_m() const { return tracker_calibration_rms_m_; }
  void set_tracker_calibration_rms_m(double m) { tracker_calibration_rms_m_ = m; }

  /// The depth camera's true intrinsics and distortion against its nominal ones.
  const DepthCameraTruth& depth_camera_truth() const { return depth_truth_; }
  void set_depth_camera_truth(const DepthCameraTruth& t) { depth_truth_ = t; }

  /// Poses in the world frame.
  Eigen::Isometry3d site_pose(int site) const;
  Eigen::Isometry3d body_pose(int body) const;
  Eigen::Isometry3d geom_pose(int geom) const;
  /// A camera's pose with the hal convention (x right, y down, z forward).
  Eigen::Isometry3d camera_pose(int camera) const;
  /// The tracker's global frame (site `tracker_frame`).
  Eigen::Isometry3d T_world_tracker() const;

  /// Distance along the unit direction `dir` from `from` (world frame) to the first static or
  /// moving geom the ray meets (mj_ray over every geom group), or a negative number when it meets
  /// none. For the scenario author's checks (what a view could see), never for a device.
  double ray(const Eigen::Vector3d& from, const Eigen::Vector3d& dir) const;

  /// Moves a mocap body (the pen, the work platform) and recomputes positions.
  void set_mocap_pose(int body, const Eigen::Isometry3d& T_world_body);

 private:
  WorldConfig config_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::vector<Hook> hooks_;
  DepthCameraTruth depth_truth_;
  double tracker_calibration_rms_m_ = 0.0;
};

}  // namespace tracetwin::sim
