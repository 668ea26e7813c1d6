// The simulated Kinect v1 behind hal::DepthCamera: the MuJoCo scene rendered from the
// flange-mounted camera through EGL, then the sensor's error model (REFERENCE.md §2):
// axial noise σz(z, θ) and lateral noise σL(θ) (Nguyen, Izadi, Lovell 2012), spatially
// correlated over the correlation window, quantisation to whole raw disparity counts,
// the projector's shadow (what the projector 7.5 cm to the side cannot light, found along
// the rectified rows of the rendered depth), grazing-angle dropouts,
// the range gate and edge erosion. Every random draw comes from the world's "kinect" stream.
#pragma once

#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/depth_camera.hpp"
#include "tracetwin/sim/depth_renderer.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct KinectSettings {
  hal::CameraIntrinsics intrinsics;  ///< `width height fx fy cx cy min_depth_m max_depth_m`
  double baseline_m = 0.075;         ///< `baseline_mm`: IR camera ↔ projector
  double doff = 1090.0;              ///< `doff`: z = 8·b·f / (doff − kd)
  double frame_rate_hz = 30.0;       ///< `frame_rate_hz`
  double max_incidence_rad = 78.0 * M_PI / 180.0;  ///< `max_incidence_deg`: grazing dropout
  /// `correlation_window_px` / `correlation_rows_px`: the axial noise's correlated part is
  /// white noise averaged over this many pixels along a row (the disparity direction) and
  /// across rows (9 × 9: the block-matching window, REFERENCE.md section 2). Real Kinect v1
  /// plane residuals are correlated longer along rows: lag-1 0.67 along, 0.48 across, 1/e at
  /// about 3 px (measured on plane patches of a public Kinect v1 RGB-D benchmark's frames),
  /// which `correlated_fraction: 0.7` with a 9 × 3 window gives (0.62, 0.47). Not the default:
  /// the scenario bounds are measured with the isotropic window.
  int correlation_window_px = 9;
  int correlation_rows_px = 9;
  /// `correlated_fraction`: share of the axial noise variance that is correlated.
  double correlated_fraction = 0.5;
  int erosion_px = 1;                ///< `erosion_px`: invalid margin around dropouts
  // Feature switches (`features:` section), all on by default.
  bool axial_noise = true;
  bool lateral_noise = true;
  bool quantise = true;
  bool shadow = true;
  bool grazing = true;
  bool range_gate = true;
  bool correlated = true;
  bool erosion = true;
  /// `static_pattern`: the correlated part stays while the camera and the scene stay, as on a
  /// real device (REFERENCE.md section 8), so that averaging frames cannot remove it. Off by
  /// default for the same reason as the 9 × 3 window above. The hand-eye calibration copes
  /// with it when it thins in image cells (core/hand_eye.hpp, `angular_thinning`).
  bool static_pattern = false;
  bool distortion = true;      ///< the device's static depth distortion (World truth)
  /// Block matching fails where its window straddles a depth step: the farther surface's pixels
  /// within half a window of the step are invalid (real frames: 4-5 px on the side away from
  /// the projector's shadow). Off by default, as `static_pattern`.
  bool step_margin = false;
  std::string camera = "kinect_depth";  ///< `camera`: the MJCF camera that gives the pose
};
/// Reads the camera section (keys besides `driver`); calls finish(). fx must equal fy.
KinectSettings load_kinect_settings(hal::ConfigSection section);

/// Axial noise σz(z, θ) in metres (Nguyen et al. 2012, REFERENCE.md §2).
double kinect_axial_sigma(double z_m, double theta_rad);
/// Lateral noise σL(θ) in pixels.
double kinect_lateral_sigma_px(double theta_rad);

/// The intrinsics an image is formed with: the nominal ones `K` moved by the truth.
hal::CameraIntrinsics kinect_true_intrinsics(const hal::CameraIntrinsics& K,
                                             const DepthCameraTruth& truth);
/// The device's static depth distortion (m, added to the true depth z) at pixel (u, v) of an
/// image formed with `K` (the true intrinsics): a fixed disparity error ∝ the squared distance
/// from the principal point, truth.distortion_m at 0.6 m in the corners; in depth ∝ z²
/// (Δz = z²·Δd / (8·b·f), REFERENCE.md section 2).
double kinect_distortion_m(const DepthCameraTruth& truth, const hal::CameraIntrinsics& K, double u,
                           double v, double z);

class SimKinect final : public hal::DepthCamera {
 public:
  SimKinect(std::shared_ptr<World> world, const KinectSettings& settings);
  ~SimKinect() override;

  hal::CameraIntrinsics intrinsics() const override { return settings_.intrinsics; }
  /// Waits one frame period on the simulated clock, then renders and applies the model.
  hal::DepthFrame capture() override;
  /// capture() without the points: depth_m and valid only.
  hal::DepthFrame capture_depth() override;
  /// n frames of capture_depth(), the error model of two at a time on both cores.
  void capture_depths(int n, const std::function<void(const hal::DepthFrame&)>& take) override;

  /// The camera's true pose in the world (hal convention). Ground truth, for tests.
  Eigen::Isometry3d T_world_camera() const;
  const KinectSettings& settings() const { return settings_; }
  /// The intrinsics the image is formed with (the device reports the nominal ones). Truth.
  hal::CameraIntrinsics true_intrinsics() const;
  /// The last noiseless linearised depth, for tests.
  const DepthImage& last_true_depth() const { return truth_; }
  /// The camera's true pose (world) at every capture so far, in order. Ground truth, for the
  /// evaluator (how far the pipeline's tracked scanner pose was off).
  const std::vector<Eigen::Isometry3d>& capture_poses() const { return capture_poses_; }

 private:
  std::shared_ptr<World> world_;
  KinectSettings settings_;
  int camera_ = -1;
  std::unique_ptr<DepthRenderer> renderer_;
  std::mt19937_64 rng_;
  DepthImage truth_;
  // What truth_ was rendered from: every geom's position and orientation, then the camera's.
  std::vector<double> rendered_scene_;
  bool scene_unchanged(const Eigen::Isometry3d& T_wc) const;
  void remember_scene(const Eigen::Isometry3d& T_wc);
  // A frame's serial part done: its seed and time.
  struct Pending {
    std::uint64_t seed;
    double time_s;
  };
  // A frame's work buffers (one set a core) and the frame itself when capture_depths hands it
  // over, kept so that each frame does not fault in fresh pages.
  struct FrameWork {
    std::vector<float> corr, white, tmp;
    std::vector<double> noisy;
    std::vector<std::uint8_t> valid_copy;
    hal::DepthFrame frame;
  };
  // The clock to the next frame, the render if the scene moved, the frame's seed and a static
  // pattern drawn again if the camera moved; `before_change` runs before either changes what
  // the frames share.
  Pending advance_frame(const std::function<void()>& before_change);
  // The axial noise has a correlated share (fresh each frame, or the static pattern).
  bool correlated_noise() const;
  // The error model on the current render: the frame from its seed, into `f`.
  void model_frame(const Pending& frame, bool points, FrameWork& w, hal::DepthFrame& f) const;
  // Its two parts: the random one from the seed (w.noisy: each measured pixel's depth, NaN where
  // nothing is measured), then the device's own (distortion, quantisation, range gate, erosion).
  void random_part(std::uint64_t seed, const hal::CameraIntrinsics& K, FrameWork& w) const;
  void device_part(const hal::CameraIntrinsics& K, FrameWork& w, hal::DepthFrame& f) const;
  std::vector<float> cos_incidence_, static_corr_;
  std::vector<std::uint8_t> lit_;
  FrameWork work_[2];
  Eigen::Isometry3d corr_pose_ = Eigen::Isometry3d::Identity();  ///< where static_corr_ was drawn
  bool corr_valid_ = false;
  int projector_side_ = 1;  ///< +1: the projector on the camera's +x side
  double next_frame_time_ = 0.0;
  std::vector<Eigen::Isometry3d> capture_poses_;
};

}  // namespace tracetwin::sim
