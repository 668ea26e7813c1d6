// A recording folder (`run --record DIR`) besides the device streams: run.txt (format, the
// recording's id, the scenario file and a hash of its content, the overrides, twin or real),
// scenario.yaml (the scenario's text as recorded) and, in the twin, truth.rec (the evaluator's
// ground truth). A replay refuses a folder whose pieces do not belong together.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "evaluate.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::tools {

/// 64-bit FNV-1a of `text`, as 16 hex digits: the scenario's content hash.
std::string content_hash(const std::string& text);

/// What a replay's --set may change: the computing stages' parameters (pipeline.*), the
/// calibrations' (calibration.*) and the bounds (expect.*), not the recorded cell, devices or
/// seed.
bool replay_can_set(const std::string& key);
inline constexpr const char* kReplayKeys =
    "a replay reruns the recorded cell and devices; only pipeline.*, calibration.* and "
    "expect.* can change";

/// The scenario a recording was made with, and what ties the folder's files together.
struct RecordedRun {
  std::string id;        ///< every stream and the truth carry it
  std::string scenario;  ///< the scenario file (absolute)
  std::string scenario_hash;
  std::vector<std::string> overrides;
  bool twin = false;
};
/// Reads DIR/run.txt and checks that the scenario file still has the recorded content
/// (an edited scenario is refused, naming both hashes). Throws std::runtime_error.
RecordedRun read_recorded_run(const std::string& dir);
/// Starts a recording in DIR: a fresh id, run.txt and scenario.yaml.
RecordedRun begin_recording(const std::string& dir, const std::string& scenario_file,
                            const std::vector<std::string>& overrides, bool twin);

/// What the evaluator knows of the twin that a replay cannot recompute.
struct RecordedTruth {
  sim::TaskCurve curve, curve_now;   ///< the true curve when taught and at the final run
  /// The real tip, pen frame; unknown when a person demonstrated with a real pen (written as
  /// NaN).
  std::optional<Eigen::Vector3d> pen_tip;
  Eigen::Vector3d tool_tcp = Eigen::Vector3d::Zero();  ///< the tool's real tip, tool frame
  /// The Kinect's real optical frame in the scanner body's frame.
  Eigen::Isometry3d T_body_scanner = Eigen::Isometry3d::Identity();
  sim::DepthCameraTruth depth_camera;  ///< the Kinect's true intrinsics and distortion
};
/// truth.rec: the RecordedTruth and the true TCP of each run.
void write_truth(const std::string& file, const std::string& recording_id,
                 const RecordedTruth& truth, const TruthRecorder& rec);
/// Refuses another recording's truth, a damaged or truncated file and appended bytes.
RecordedTruth read_truth(const std::string& file, const std::string& recording_id,
                         TruthRecorder& rec);

}  // namespace tracetwin::tools
