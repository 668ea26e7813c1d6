// The optical tracker interface (OptiTrack in the real cell, sim::SimTracker in the twin).
#pragma once

#include <string>
#include <vector>

#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

class Tracker {
 public:
  virtual ~Tracker() = default;

  /// Names of the rigid bodies this tracker reports (e.g. "pen", "tool", "scanner", "work").
  virtual std::vector<std::string> body_names() const = 0;

  /// Frame rate, Hz.
  virtual double rate_hz() const = 0;

  /// Blocks until the next frame and returns it. Time advances by one frame period:
  /// wall-clock I/O on hardware, the shared simulated clock in the twin.
  virtual TrackerFrame next_frame() = 0;

  /// Measures one body while it stands still: the mean of its valid samples over
  /// `duration_s`, leaving out the frames that fit their markers 3× worse than the median frame
  /// or sit 3× farther from the median position than the median frame does (a reflection taken
  /// for a marker, a marker half hidden). Returns an invalid sample if no frame was valid.
  /// Throws std::invalid_argument naming the body if this tracker has no such body.
  virtual RigidBodySample measure(const std::string& body, double duration_s);

  /// Asks the tracking system to record a take (Motive: the StartRecording command). Frames
  /// then carry `recording` until the take is stopped (by the operator in Motive, or, in the
  /// twin's emulator, when the demonstration is over). Throws std::runtime_error where the
  /// tracker cannot be asked.
  virtual void start_recording();
  /// Asks the tracking system to stop the take (Motive: StopRecording): the person ends it from
  /// the pipeline's side instead of the tracking system's. Throws std::runtime_error where the
  /// tracker cannot be asked.
  virtual void stop_recording();
};

}  // namespace tracetwin::hal
