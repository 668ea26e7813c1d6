// The simulated optical tracker behind hal::Tracker, working like the real system
// (thesis §2.1, §4.1; REFERENCE.md §3): six cameras see each marker only inside their field
// of view, in range and along an unblocked ray (mj_ray through the whole scene); each seen
// marker is a 2D centroid with pixel noise, biased toward its visible part when partly
// hidden; markers seen by two or more cameras are triangulated (DLT, rays whose residual is
// too large dropped as the vendor's reconstruction does); rigid
// bodies are fitted to the unlabelled 3D points, the correspondence found from the pairwise
// distances alone, so symmetric partial views can flip a body; ghost markers from
// reflections and an optional vibration of the camera frame add outliers. The triangulation
// uses the camera poses the wand calibration gave (cell.errors.tracker_calibration_mm), not
// the true ones, and the frame's vibration moves the cameras away from them.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/tracker.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct TrackedBodyConfig {
  std::string name;           ///< output name: pen, tool, scanner, work
  std::string body;           ///< MJCF body whose frame is the rigid body's frame
  std::string marker_prefix;  ///< its marker geoms are named PREFIX1, PREFIX2, ...
};

struct TrackerSettings {
  double rate_hz = 120.0;                     ///< `rate_hz`: Flex 13 at 120 FPS (thesis §2.1)
  std::string camera_prefix = "tracker_cam";  ///< `camera_prefix`: MJCF cameras PREFIX1..N
  int image_width = 1280;  ///< `image_width`, `image_height`: Flex 13 (REFERENCE.md §3)
  int image_height = 1024;
  double hfov_rad = 56.0 * M_PI / 180.0;  ///< `hfov_deg`
  double pixel_noise_px = 0.04;  ///< `pixel_noise_px`: centroid σ (tuned to thesis Table 4.1)
  double min_range_m = 0.3;      ///< `min_range_m`, `max_range_m`
  double max_range_m = 6.0;
  double max_hidden_fraction = 0.5;  ///< `max_hidden_fraction`: blobs hidden more are dropped
  /// `max_ray_residual_px`: a ray whose reprojection residual exceeds this is dropped while
  /// three or more remain; two rays that disagree give no point. [model] 5σ of the centroid
  /// noise: a partly hidden blob biased by more (about 10 % of its disk hidden) is caught.
  double max_ray_residual_px = 0.2;
  double distance_tolerance_m = 2e-3;  ///< `distance_tolerance_mm`: marker-distance match
  /// `max_marker_error_mm`: a fit whose mean marker error exceeds this is rejected (a
  /// coincidental match of other markers), the sample invalid.
  double max_marker_error_m = 1e-3;
  double ghost_rate = 0.0;           ///< `ghost_rate`: ghost markers per frame (reflections)
  double ghost_offset_max_m = 6e-3;  ///< `ghost_offset_max_mm`: how far from a real marker
  double vibration_m = 0.0;          ///< `vibration_mm`: camera-frame vibration amplitude
  double vibration_hz = 8.0;         ///< `vibration_hz`
  std::vector<TrackedBodyConfig> bodies = {{"pen", "pen", "pen_m"},
                                           {"tool", "tool", "tool_m"},
                                           {"scanner", "scanner", "scanner_m"},
                                           {"work", "work", "work_m"}};
};
/// Reads the tracker section (keys besides `driver`); calls finish().
TrackerSettings load_tracker_settings(hal::ConfigSection section);

/// Visibility and centroid of one marker in one camera (exposed for tests).
struct MarkerView {
  bool visible = false;
  double hidden_fraction = 0.0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< centroid with bias, before noise
};

class SimTracker final : public hal::Tracker {
 public:
  SimTracker(std::shared_ptr<World> world, const TrackerSettings& settings);
  ~SimTracker() override;

  std::vector<std::string> body_names() const override;
  /// The body's markers in its frame, as its rigid-body model (the tracker's calibration of the
  /// body) holds them; throws std::invalid_argument for a body it does not track.
  std::vector<Eigen::Vector3d> marker_layout(const std::string& body) const;
  double rate_hz() const override { return settings_.rate_hz; }
  hal::TrackerFrame next_frame() override;

  /// Measures the current state without advancing time.
  hal::TrackerFrame measure_now();
  /// How camera c sees marker geom g now (no noise). For tests.
  MarkerView view(int camera, int marker_geom) const;
  int camera_count() const;
  /// Marker views (one camera, one frame) that went into the triangulation, per body in the
  /// configured order, and how many of them were partly hidden (their centroid shifted toward
  /// the visible part, thesis §4.1). Ground truth for tuning a marker layout; the real system
  /// cannot tell.
  struct ViewStats {
    std::string body;
    std::uint64_t views = 0, partly_hidden = 0;
    /// rays the reconstruction dropped (residual too large); two rays that disagree, which
    /// leave no point, count once
    std::uint64_t rays_dropped = 0;
  };
  std::vector<ViewStats> view_stats() const;
  const TrackerSettings& settings() const { return settings_; }
  /// The RMS 3D error over the tracked volume (the bodies' bounding box when the tracker was
  /// made, with 0.2 m around it) of noise-free points triangulated with the calibrated camera
  /// poses by every camera that has them in view and range: the world's
  /// tracker_calibration_rms_m once drawn, 0 with exact poses. Ground truth, for tests.
  double calibration_rms_m() const;

 private:
  struct Camera;
  struct Body;
  void draw_calibration_errors();
  // One frame's steps (measure_now): the cameras placed, the occluders near each body's lines
  // of sight, the markers triangulated, ghosts added, each body fitted to the unlabelled cloud.
  void place_cameras(double t);
  void find_body_occluders();
  void triangulate_markers(std::vector<Eigen::Vector3d>& points);
  void add_ghosts(std::vector<Eigen::Vector3d>& points);
  hal::RigidBodySample fit_body(std::size_t body, const std::vector<Eigen::Vector3d>& cloud,
                                double t) const;
  std::shared_ptr<World> world_;
  TrackerSettings settings_;
  std::vector<Camera> cameras_;
  std::vector<Body> bodies_;
  std::vector<ViewStats> stats_;
  std::vector<int> geom_body_;  // marker geom id -> index into bodies_ (-1: none)
  std::vector<double> geom_hit_radius_;  // per geom: where a ray can hit it, about its centre
  mutable std::vector<int> near_geoms_;  // view()'s work list: the geoms near a line of sight
  std::vector<std::vector<int>> body_occluders_;  // per camera × body, this frame's near geoms
  MarkerView view(int camera, int marker_geom, const std::vector<int>& occluders) const;
  bool gather_blockers(int marker_geom, const std::vector<int>& occluders,
                       const Eigen::Vector3d& camera, const Eigen::Vector3d& marker,
                       double radius) const;
  bool ray_blocked(int marker_geom, const Eigen::Vector3d& camera, const Eigen::Vector3d& target,
                   double radius) const;
  std::mt19937_64 rng_;
  std::uint64_t frame_ = 0;
  double next_time_ = -1.0;
  double focal_px_ = 0.0;
  Eigen::AlignedBox3d volume_;  // the tracked volume calibration_rms_m() measures over
};

}  // namespace tracetwin::sim
