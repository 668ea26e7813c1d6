// The depth camera interface (Kinect v1 through libfreenect, or sim::SimKinect).
#pragma once

#include <functional>
#include <stdexcept>

#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

/// A device's stream has ended for good (the end of a recording being replayed): not a
/// fault of the device, but no further frame will come.
class EndOfStream : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A replayed device was asked for a call the recorded run did not make (another call, other
/// arguments, another order): the run has left what was recorded, as new parameters make it.
class ReplayDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DepthCamera {
 public:
  virtual ~DepthCamera() = default;

  virtual CameraIntrinsics intrinsics() const = 0;

  /// Blocks until one depth frame is captured and returns it; the point cloud is in the
  /// camera (scanner) frame. Throws EndOfStream when a replayed recording has no more frames.
  virtual DepthFrame capture() = 0;

  /// The same as capture() for a caller that reads only `depth_m` and `valid` (one that
  /// combines frames and derives the points once): a device may leave `points`,
  /// `point_pixel` and `depth_mm` empty.
  virtual DepthFrame capture_depth() { return capture(); }

  /// `n` frames of capture_depth() in a row, each handed to `take` in capture order (a frame
  /// lives only during its call); a device may compute several at once.
  virtual void capture_depths(int n, const std::function<void(const DepthFrame&)>& take) {
    for (int k = 0; k < n; ++k) take(capture_depth());
  }
};

}  // namespace tracetwin::hal
