// `tracetwin run`: one scenario through the pipeline on the twin or real devices, its report and programs.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "recording.hpp"
#include "training_score.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

struct RunOptions {
  bool progress = true;  ///< stage progress on stderr
  DeviceWrappers wrap;   ///< decorators around the devices (dumping)
  /// `--record DIR`: every device call and its result to DIR (tracker.rec, camera.rec,
  /// robot.rec), with run.txt, scenario.yaml and, in the twin, truth.rec (recording.hpp).
  std::string record_dir;
  /// `--replay DIR`: the devices replay DIR; the scenario is the recorded one.
  std::string replay_dir;
  /// The replay's own `--set` (already in the scenario): the stages whose device calls they
  /// change are not replayed (report.json `replay`), the run exits 1.
  std::vector<std::string> replay_overrides;
  /// `calibrate all --out FILE`: the run stops once the cell is calibrated and writes the cell
  /// calibration file (core/cell_calibration.hpp) instead of a report.
  std::string calibration_file;
  /// When set, the demonstration's training score (training_score.hpp) is stored here too
  /// (`tracetwin score`); it is in report.json `training` either way.
  std::optional<TrainingScore>* training = nullptr;
  /// Follows the run beside the evaluator (tracetwin ui: live view, steps, reviews).
  core::PipelineObserver* observer = nullptr;
  /// The twin only (not a replay): called once its devices are made, before the pipeline
  /// runs, with its world and the task's true curve (tracker frame): a live view hooks it.
  std::function<void(std::shared_ptr<sim::World>, const sim::TaskCurve&)> on_devices;
  /// The twin's operator: polled while it pivots or demonstrates; true ends the take there (the
  /// person pressed stop). A real tracker's take is stopped by Tracker::stop_recording instead.
  std::function<bool()> take_stopped;
};

/// Runs the scenario's pipeline and writes DIR/report.json, report.html, the programs (.JBI,
/// .csv) and the depth PNGs. In the twin the report holds the ground-truth figures; on real
/// devices only what the pipeline measures itself. Returns 0 when the run completes and meets
/// `expect:`, 1 when it completes but misses a bound, 2 on any error (devices, a stage, the
/// replay, the outputs): the report then says pass false, the error and where it happened.
/// Outputs are staged and moved into place at the end (output_folder.hpp); a failed run
/// writes no program.
int run_scenario(const LoadedScenario& scenario, const std::string& out_dir,
                 const RunOptions& options = {});

}  // namespace tracetwin::tools
