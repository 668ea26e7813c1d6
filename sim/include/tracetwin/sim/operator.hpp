// The simulated operator: a hand that traces a task curve with the teaching pen (a mocap
// body), with the errors of a real hand (REFERENCE.md §4, thesis §8.1): a slow lateral error
// (Ornstein–Uhlenbeck), tremor (8–12 Hz), grip drift and tilt, rare mistakes (slips, pauses,
// corner overshoot), a speed that drops at corners, and a one-sided error along the surface
// normal (the pen is pressed on the surface: it lifts, it does not sink). The hand geom moves
// with the pen and occludes markers as a hand would. The ideal tip path is ground truth.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct OperatorSettings {
  double speed_m_s = 0.04;             ///< `speed_mm_s`: tracing speed (REFERENCE.md §4: 20–80)
  double corner_speed_fraction = 0.3;  ///< `corner_speed_fraction`: speed at a sharp corner
  double lateral_rms_m = 0.8e-3;       ///< `lateral_rms_mm`: slow error across the curve
  double lateral_tau_s = 0.7;          ///< `lateral_tau_s`: its correlation time
  double lift_rms_m = 0.3e-3;          ///< `lift_rms_mm`: the one-sided error off the surface
  double tremor_rms_m = 0.15e-3;       ///< `tremor_rms_mm`: 8–12 Hz
  double drift_m = 1.5e-3;             ///< `drift_mm`: slow drift over 30 s
  double tilt_rad = 20.0 * M_PI / 180.0;       ///< `tilt_deg`: pen tilt from the normal, trailing
  double tilt_drift_rad = 2.0 * M_PI / 180.0;  ///< `tilt_drift_deg`: over 30 s
  double slip_rate_hz = 0.05;   ///< `slip_rate_hz`: slips (0.2–0.6 s long) per second
  double slip_max_m = 4e-3;     ///< `slip_max_mm`: slips are 2 mm to this
  double pause_rate_hz = 0.05;  ///< `pause_rate_hz`: pauses (0.3–1 s) per second
  double overshoot_m = 3e-3;    ///< `overshoot_mm`: past a sharp corner before turning
  double settle_s = 0.5;        ///< `settle_s`: holding still at the start and the end
  /// A user's mistake (paper §V: the path rises above a flat surface mid-segment): the tip
  /// lifted off the surface by up to `mistake_mm`, a smooth bump `mistake_length_mm` long
  /// centred `mistake_at` (fraction of the curve's length) along it. 0: none.
  double mistake_m = 0.0;
  double mistake_length_m = 40e-3;
  double mistake_at = 0.5;
};
OperatorSettings load_operator_settings(hal::ConfigSection section);

class Operator {
 public:
  /// Binds the pen body `pen` (and its tip site `pen_tip`) of the world.
  Operator(std::shared_ptr<World> world, const OperatorSettings& settings);

  /// Plans a demonstration of `curve` (tracker frame, from GroundTruth) starting now, and
  /// drives the pen through it as the simulated clock advances.
  void start(const TaskCurve& curve);
  /// Holds the pen still with its tip at `tip_world`, axis tilted by `tilt_rad` about the
  /// world x axis (for static recordings).
  void hold(const Eigen::Vector3d& tip_world, double tilt_rad = 0.0);
  /// Pivots the pen about a fixed tip for `seconds` (pivot calibration), sweeping a cone of
  /// half-angle `cone_rad`.
  void pivot(const Eigen::Vector3d& tip_world, double seconds, double cone_rad);

  /// True once the demonstration (or pivot) has ended.
  bool done() const;
  double end_time() const { return t_end_; }
  /// The tip path the operator actually produced (world frame), sampled at the physics rate.
  /// Ground truth, for the evaluator and tests.
  const std::vector<Eigen::Vector3d>& demonstrated_tip() const { return tip_; }
  const std::vector<double>& demonstrated_time() const { return time_; }

 private:
  void hook(World& w);
  std::shared_ptr<World> world_;
  OperatorSettings settings_;
  int pen_body_ = -1;
  Eigen::Vector3d tip_offset_ = Eigen::Vector3d::Zero();  // tip in the pen frame (true)
  std::mt19937_64 rng_;
  double t0_ = 0.0, t_end_ = 0.0;
  std::vector<double> time_;
  std::vector<Eigen::Isometry3d> pose_;  // T_world_pen per sample
  std::vector<Eigen::Vector3d> tip_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace tracetwin::sim
