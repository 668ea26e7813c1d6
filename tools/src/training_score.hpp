// Operator training: a demonstration scored against the task's ground truth (the twin's task
// curve where the tracker saw the work object). What a trainer watches for in a traced path:
// how far the tip left the task, whether it covered the task from start to end, whether the
// speed and the pen's tilt were steady, and pauses; each with a hint a person can act on.
// Only tools/ sees the truth (DESIGN.md), so the score lives here, beside the evaluator.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "tracetwin/hal/types.hpp"
#include "tracetwin/sim/ground_truth.hpp"

namespace tracetwin::tools {

/// The references each part of the score is measured against, and what they come from.
struct TrainingParams {
  /// A hand-indicated edge has sigma 0.5-1 mm and max 2-5 mm (thesis §8.1, REFERENCE.md §4):
  /// a mean deviation of 1 mm and a max of 3.5 mm halve their parts of the score (e^-0.69).
  double deviation_mean_ref_mm = 1.0 / 0.693;
  double deviation_max_ref_mm = 3.5 / 0.693;
  /// A stretch farther off the task than this gets a hint: beyond a careful hand's 1.5 mm RMS
  /// (REFERENCE.md §4's upper figure).
  double deviation_hint_mm = 1.5;
  /// The task's start and end left out: the pipeline can extend or trim a path by about
  /// `pipeline.ends.allowance_mm` (3 mm); a gap of 3 mm halves the coverage part.
  double coverage_ref_mm = 3.0 / 0.693;
  /// Tracing speed: 20-80 mm/s is what a hand does (REFERENCE.md §4); the tracker's 120 Hz and
  /// the Kalman filter's model are set for it. Outside it the hint asks to speed up or slow down.
  double speed_min_mm_s = 20.0, speed_max_mm_s = 80.0;
  /// The speed's coefficient of variation while moving (corners slow a hand to ~0.3 of its
  /// speed, REFERENCE.md §4): 0.35 halves the steadiness part.
  double speed_cv_ref = 0.35 / 0.693;
  /// Tilt drifts 1-3° in 30 s for a steady grip (REFERENCE.md §4): a 3° spread halves the part.
  double tilt_std_ref_deg = 3.0 / 0.693;
  /// Below this tip speed the pen counts as still; a pause is a stop this long or longer
  /// inside the demonstration (a hand's pauses are 0.3-1 s, REFERENCE.md §4).
  double still_mm_s = 5.0, pause_min_s = 0.3;
  /// 1 s paused in all halves the pauses part.
  double pause_ref_s = 1.0 / 0.693;
  /// Speeds from positions averaged over this window: it spans two periods of the 8-12 Hz
  /// tremor (REFERENCE.md §4), which is not the hand's speed.
  double smoothing_s = 0.2;
  /// Samples farther than this from the task are not on it (approach, a pen put down).
  double on_task_mm = 10.0;
};

/// What the pipeline then made of the demonstration (the evaluator's figures).
struct TrainingOutcome {
  bool present = false;
  std::optional<double> reconstructed_max_mm, executed_corrected_max_mm,
      executed_corrected_mean_mm;
  bool pass = false;
  std::string failed_stage;
};

struct TrainingScore {
  double score = 0.0;  ///< 0-100: the parts' weighted mean (weights in training_score.cpp)
  struct Part {
    std::string name;
    double value = 0.0;  ///< 0-1
    double weight = 0.0;
  };
  std::vector<Part> parts;
  std::size_t samples = 0;  ///< valid tip samples on the task
  double duration_s = 0.0;  ///< from the first move to the last
  double deviation_max_mm = 0.0, deviation_mean_mm = 0.0;
  double worst_at_mm = 0.0;  ///< arc length along the task of the max deviation
  double task_length_mm = 0.0;
  double start_gap_mm = 0.0, end_gap_mm = 0.0;  ///< task left out at its start and its end
  double coverage = 0.0;                        ///< share of the task's length traced (1 mm bins)
  double speed_mean_mm_s = 0.0, speed_cv = 0.0;
  /// The pen's tilt from the surface normal (mean), and the spread of its axis about its mean
  /// direction in the task's frame (RMS angle).
  double tilt_mean_deg = 0.0, tilt_std_deg = 0.0;
  int pauses = 0;
  double paused_s = 0.0;
  /// Per valid sample in time order: its place along the task and its distance from it (the
  /// trace's colour in the UI and the report).
  std::vector<double> arc_mm, deviation_mm, time_s;
  std::vector<std::string> hints;
  TrainingOutcome outcome;
};

/// Scores a take of the pen (`pen`, the teach stage's frames, tracker frame) with the tip the
/// run used (`tip_offset`, pen frame) against `task` (tracker frame, unit normals). Throws
/// std::invalid_argument when the take has no valid sample on the task.
TrainingScore score_demonstration(const std::vector<hal::RigidBodySample>& pen,
                                  const Eigen::Vector3d& tip_offset, const sim::TaskCurve& task,
                                  const TrainingParams& params = {});

/// `v` with `digits` decimals (the hints' numbers).
std::string fixed_text(double v, int digits);

/// Each task point's arc length from the task's start, m (one more entry: a closed task's way
/// back to its first point).
std::vector<double> task_arc_lengths(const sim::TaskCurve& task);
/// Where `p` (same frame) is against the task: its distance from the curve and the arc length
/// of the nearest point, m (`arc` from task_arc_lengths); zeros for a task of < 2 points.
struct TaskPlace {
  double distance_m = 0.0, arc_m = 0.0;
};
TaskPlace place_on_task(const sim::TaskCurve& task, const std::vector<double>& arc,
                        const Eigen::Vector3d& p);

/// The score as JSON (report.json `training`, `tracetwin score --json`). `with_series` adds the
/// per-sample arrays.
nlohmann::json training_json(const TrainingScore& s, bool with_series);
/// A few lines for a person: the score, its parts and the hints.
std::string training_text(const TrainingScore& s);

}  // namespace tracetwin::tools
