// The depth camera interface (Kinect v1 through libfreenect, or sim::SimKinect).
#pragma once

#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

class DepthCamera {
 public:
  virtual ~DepthCamera() = default;

  virtual CameraIntrinsics intrinsics() const = 0;

  /// Blocks until one depth frame is captured and returns it; the point cloud is in the
  /// camera (scanner) frame.
  virtual DepthFrame capture() = 0;
};

}  // namespace tracetwin::hal
