// Record and replay: every device call of a run, its arguments and what it returned (tracker
// frames and measurements, depth frames, robot commands, feedback, kinematics, errors), in call
// order, one file per device. A replay device answers the same calls with the recorded results,
// so the pipeline reruns offline, number for number. A call the recording does not have next,
// with other arguments (an IK target, a trajectory, a body) or, with a shared CallOrder, in
// another order across the devices throws hal::ReplayDiverged naming both: the replay was asked
// something else (other parameters), and what the recorded run answered no longer applies.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "tracetwin/hal/depth_camera.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::drivers {

/// The order of one run's calls across its devices. Give the same one to the three record_*
/// (or replay_*) functions of a recording: each event carries its place, and a replay checks
/// it. Null: the device's own order (a replay then checks only that device's sequence).
struct CallOrder {
  std::uint64_t next = 0;
};

/// The files in a recording folder.
struct RecordingFiles {
  std::string tracker, camera, robot;
  explicit RecordingFiles(const std::string& dir);
};

/// Each file is checksummed per event and carries `recording_id`, the same in every file of
/// one recording (files of different recordings are refused together).
std::unique_ptr<hal::Tracker> record_tracker(std::unique_ptr<hal::Tracker> inner,
                                             const std::string& file,
                                             const std::string& recording_id,
                                             std::shared_ptr<CallOrder> order = nullptr);
std::unique_ptr<hal::DepthCamera> record_camera(std::unique_ptr<hal::DepthCamera> inner,
                                                const std::string& file,
                                                const std::string& recording_id,
                                                std::shared_ptr<CallOrder> order = nullptr);
std::unique_ptr<hal::Robot> record_robot(std::unique_ptr<hal::Robot> inner, const std::string& file,
                                         const std::string& recording_id,
                                         std::shared_ptr<CallOrder> order = nullptr);
/// The end-of-demonstration callback, recorded in the tracker's stream (the tracker must come
/// from record_tracker).
std::function<bool()> record_demonstration_done(hal::Tracker& recording_tracker,
                                                std::function<bool()> done);

/// Throw std::runtime_error naming the file when it cannot be read, is not a recording or
/// belongs to another recording than `recording_id` (empty: any). A damaged or truncated event
/// is an error naming the file, the offset and the event, when the replay reaches it.
std::unique_ptr<hal::Tracker> replay_tracker(const std::string& file,
                                             const std::string& recording_id,
                                             std::shared_ptr<CallOrder> order = nullptr);
std::unique_ptr<hal::DepthCamera> replay_camera(const std::string& file,
                                                const std::string& recording_id,
                                                std::shared_ptr<CallOrder> order = nullptr);
std::unique_ptr<hal::Robot> replay_robot(const std::string& file, const std::string& recording_id,
                                         std::shared_ptr<CallOrder> order = nullptr);
/// After a replayed run: throws when any replay device has events the run did not ask for
/// (bytes appended to a file, or a longer run's recording), naming the file and offset.
/// Devices that are not replays are ignored.
void check_replay_finished(const hal::Tracker& tracker, const hal::DepthCamera& camera,
                           const hal::Robot& robot);
/// The recorded end-of-demonstration answers (from a replay_tracker), for a run recorded with
/// such a callback (the twin); a real cell's run taught by the recording flag had none.
std::function<bool()> replay_demonstration_done(hal::Tracker& replay_tracker);

}  // namespace tracetwin::drivers
