// The evaluator: the pipeline's results against the simulator's ground truth. Only tools/
// sees both (DESIGN.md): core never learns the truth.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tracetwin/core/pipeline.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/sim/ground_truth.hpp"

namespace tracetwin::tools {

/// Distances of a point set to a reference curve (mm), with the arc length of each point.
struct ErrorStats {
  bool present = false;
  double max_mm = 0.0, mean_mm = 0.0, rms_mm = 0.0;
  /// The mean signed offset from the reference curve (points minus their closest curve
  /// points), split along the curve's normal and its binormal (tangent × normal), mm: a bias
  /// shows here where max/mean/rms only show a size. Only set by evaluate() for paths.
  bool offset_present = false;
  double offset_normal_mm = 0.0, offset_binormal_mm = 0.0;
  /// Each point's error along the true surface normal at its closest curve point (off the
  /// working face, or into it), as a size: max and mean, mm. Set for the reconstructed and the
  /// corrected path: on a task over a face with no edge, where across the face the path runs
  /// only the hand says; this is the part the scan decides.
  bool normal_present = false;
  double normal_max_mm = 0.0, normal_mean_mm = 0.0;
  std::size_t points = 0;
  /// Per point, for the report's plots: where along the reference (its arc length at the
  /// point's closest point there) and how far from it.
  std::vector<double> arc_mm, error_mm;
};
ErrorStats error_stats(const core::Points& points, const core::Points& reference);
/// error_stats and the error along the curve's normals (ErrorStats::normal_*); normals[i] is
/// the unit surface normal at reference[i].
ErrorStats error_stats(const core::Points& points, const core::Points& reference,
                       const std::vector<Eigen::Vector3d>& normals);

/// `expect:`: upper bounds on report figures, keys like `reconstructed_max_mm`,
/// `orientation_mean_deg`; unknown keys are errors. `compute_seconds` is a budget: reported
/// when exceeded (Evaluation::timing), never a missed bound.
struct Expectations {
  std::map<std::string, double> max;
};
Expectations load_expectations(hal::ConfigSection expect);
/// The figure names `expect:` accepts.
std::vector<std::string> expectation_keys();

/// The truth TCP while the robot is on the path (recorded by a world hook).
struct TruthRecorder : core::PipelineObserver {
  /// `world` null: a run on real devices, nothing to record but the progress.
  explicit TruthRecorder(std::shared_ptr<sim::World> world);
  void stage_started(const std::string& stage) override;
  void stage_finished(const std::string& stage, double seconds) override;
  void stage_failed(const std::string& stage) override;
  void on_path(const std::string& run, bool active) override;
  bool tool_tip_in_cone(int pose, int poses) override {
    return on_tool_tip ? on_tool_tip(pose, poses) : false;
  }
  void stage_result(const std::string& stage, const core::PipelineResult& r) override {
    if (also) also->stage_result(stage, r);
  }
  bool accept(const std::string& what, const core::PipelineResult& r) override {
    return also ? also->accept(what, r) : true;
  }
  bool retry(const std::string& stage, const std::string& error) override {
    return also ? also->retry(stage, error) : false;
  }
  /// A second observer that sees every call (a live view, a person reviewing the steps).
  core::PipelineObserver* also = nullptr;
  /// Who sets the tool's tip in the calibration cone (the twin's operator, or a replay).
  std::function<bool(int, int)> on_tool_tip;
  const std::map<std::string, core::Points>& tcp() const { return state_->tcp; }  ///< per run
  /// A replay: the true TCP as the recording kept it.
  void set_tcp(std::map<std::string, core::Points> tcp) { state_->tcp = std::move(tcp); }
  /// Extra actions of the CLI at a stage's start (true) and end (false).
  std::function<void(const std::string&, bool)> on_stage;
  bool progress = true;  ///< to stderr

 private:
  std::shared_ptr<sim::World> world_;
  std::shared_ptr<sim::GroundTruth> truth_;
  struct State {
    std::string active;
    std::map<std::string, core::Points> tcp;
  };
  std::shared_ptr<State> state_ = std::make_shared<State>();  // the world hook holds it weakly
};

struct Evaluation {
  ErrorStats demonstrated, reconstructed, executed_initial, executed_corrected;
  ErrorStats filtered, path_only, registered, scan_edges;  ///< intermediate stages
  ErrorStats self_initial, self_corrected;  ///< tracker-measured TCP vs the desired targets
  double orientation_max_deg = 0.0, orientation_mean_deg = 0.0;
  bool orientation_present = false;
  std::size_t orientation_worst = 0;  ///< target index of the max
  std::vector<double> orientation_deg;  ///< each target's, in order
  std::size_t targets = 0;
  /// The twin's tracker, per body over the whole run: the share of its marker views that were
  /// partly hidden, and of them the share of rays the reconstruction dropped (residual too
  /// large). Empty on real devices or a recorded one.
  struct TrackerViews {
    std::string body;
    double partly_hidden = 0.0, rays_dropped = 0.0;
  };
  std::vector<TrackerViews> tracker_views;
  /// The twin's Kinect, per scan: how far the scanner pose the pipeline used (tracked body ·
  /// mount calibration) is from the camera's true pose at the capture, and what that moves a
  /// point on the optical axis at the scan standoff by. Empty without the twin's camera.
  struct ScanPose {
    double position_mm = 0.0, angle_deg = 0.0, at_standoff_mm = 0.0;
  };
  std::vector<ScanPose> scan_poses;
  /// The twin only: the pen tip the run used against the real one (cell.errors.pen_tip), mm.
  std::optional<double> pen_tip_error_mm;
  /// The twin only: the TCP the run used (tool body frame) against the real tip
  /// (cell.errors.tool_tcp), mm.
  std::optional<double> tool_tcp_error_mm;
  /// The twin only: the scanner mount the run used against the real one (cell.errors.
  /// scanner_mount): translation (mm), rotation (deg), and how far apart the two put a point on
  /// the optical axis at the scan stand-off (mm).
  struct MountError {
    double mm = 0.0, deg = 0.0, at_standoff_mm = 0.0;
    Eigen::Vector3d xyz_mm = Eigen::Vector3d::Zero();  ///< T_true⁻¹ · T_used, optical frame
    /// Where the calibrated scanner (mount and the camera's correction) puts the points of a
    /// surface at the stand-off facing it, against where they are: over a 9 × 7 pixel grid.
    double points_rms_mm = 0.0, points_max_mm = 0.0;
    double true_focal_scale_pct = 0.0;  ///< the camera's real focal length against the reported
  };
  std::optional<MountError> scanner_mount_error;
  std::map<std::string, double> figures;  ///< flattened, for `expect:`
  std::vector<std::string> misses;        ///< "key: value > bound"
  bool pass = false;
  /// expect.compute_seconds over its budget: reported, not a miss (wall time is no verdict).
  std::vector<std::string> timing;
};
/// `truth` is the task curve (tracker frame); the test run is compared with it moved
/// `test_offset_m` along its normals (where the test run is meant to be).
/// `truth_now` is the curve where the work object is at execution (the same curve unless the
/// scenario moves it after programming). Null truth (a real cell): only the figures the
/// pipeline measures itself (self-consistency, registration, calibration, compute time).
Evaluation evaluate(const core::PipelineResult& r, const sim::TaskCurve* truth,
                    const sim::TaskCurve* truth_now, const TruthRecorder& rec, double test_offset_m,
                    const Expectations& expect);

}  // namespace tracetwin::tools
