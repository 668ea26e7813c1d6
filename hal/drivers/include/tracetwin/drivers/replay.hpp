// Record and replay: every device call of a run and what it returned (tracker frames and
// measurements, depth frames, robot commands, feedback, kinematics, errors), in call order,
// one file per device. A replay device answers the same calls with the recorded results, so
// the pipeline reruns offline, number for number; a call the recording does not have next is
// an error naming both (the replay was asked something else: other parameters).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "tracetwin/hal/depth_camera.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::drivers {

/// The files in a recording folder.
struct RecordingFiles {
  std::string tracker, camera, robot;
  explicit RecordingFiles(const std::string& dir);
};

std::unique_ptr<hal::Tracker> record_tracker(std::unique_ptr<hal::Tracker> inner,
                                             const std::string& file);
std::unique_ptr<hal::DepthCamera> record_camera(std::unique_ptr<hal::DepthCamera> inner,
                                                const std::string& file);
std::unique_ptr<hal::Robot> record_robot(std::unique_ptr<hal::Robot> inner,
                                         const std::string& file);
/// The end-of-demonstration callback, recorded in the tracker's stream (the tracker must come
/// from record_tracker).
std::function<bool()> record_demonstration_done(hal::Tracker& recording_tracker,
                                                std::function<bool()> done);

/// Throw std::runtime_error naming the file when it cannot be read or is not a recording.
std::unique_ptr<hal::Tracker> replay_tracker(const std::string& file);
std::unique_ptr<hal::DepthCamera> replay_camera(const std::string& file);
std::unique_ptr<hal::Robot> replay_robot(const std::string& file);
/// The recorded end-of-demonstration answers (from a replay_tracker), for a run recorded with
/// such a callback (the twin); a real cell's run taught by the recording flag had none.
std::function<bool()> replay_demonstration_done(hal::Tracker& replay_tracker);

}  // namespace tracetwin::drivers
