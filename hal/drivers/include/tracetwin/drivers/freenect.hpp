// The Kinect v1 through libfreenect (REFERENCE.md §6), behind hal::DepthCamera. Depth comes in
// the 11-bit raw mode and is converted to metres here with z = 8·b·f / (doff − raw) (raw 2047:
// no data), because fakenect 0.5.3 aborts on FREENECT_DEPTH_MM. Against a recording, the same
// binary runs with LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect and FAKENECT_PATH=DIR.
// libfreenect's header stays in freenect.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/depth_camera.hpp"

namespace tracetwin::drivers {

struct FreenectSettings {
  int index = 0;                     ///< `index`: which Kinect
  hal::CameraIntrinsics intrinsics;  ///< `width height fx fy cx cy min_depth_m max_depth_m`
  double baseline_m = 0.075;         ///< `baseline_mm`
  double doff = 1090.0;              ///< `doff`
  double timeout_s = 2.0;            ///< `timeout_s`: no depth frame this long is an error
};
/// Reads `devices.camera` (besides `driver`); calls finish(). The resolution must be 640×480
/// (libfreenect's medium depth mode).
FreenectSettings load_freenect_settings(hal::ConfigSection section);

/// raw 11-bit values → metres (0 where invalid or outside the range gate), as the driver does.
void raw_to_depth(const std::vector<std::uint16_t>& raw, const FreenectSettings& s,
                  hal::DepthFrame& frame);

class FreenectCamera final : public hal::DepthCamera {
 public:
  /// Opens device `index` and starts its depth stream; throws naming what failed.
  explicit FreenectCamera(const FreenectSettings& settings);
  ~FreenectCamera() override;
  hal::CameraIntrinsics intrinsics() const override { return settings_.intrinsics; }
  /// The next depth frame. Throws hal::EndOfStream when libfreenect stops delivering (the end
  /// of a fakenect recording), std::runtime_error after timeout_s without a frame.
  hal::DepthFrame capture() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  FreenectSettings settings_;
};

/// Writes a recording in fakenect's format (fakenect/record.c): INDEX.txt and one
/// `d-<time %f>-<timestamp %u>.pgm` per frame, header "P5 640 480 65535\n" then the raw
/// values as little-endian uint16 (not standard PGM byte order). Frame times are written 1/30 s
/// apart so the replay runs at the Kinect's rate.
class FakenectWriter {
 public:
  explicit FakenectWriter(const std::string& directory);
  /// Appends one frame; `raw` holds width*height 11-bit values (2047 = no data).
  void write_depth(const std::vector<std::uint16_t>& raw, int width, int height);
  int frames() const { return frames_; }

 private:
  std::string dir_;
  int frames_ = 0;
};

/// Reads the raw values of one fakenect depth file (for tests and tools).
std::vector<std::uint16_t> read_fakenect_depth(const std::string& file, int* width = nullptr,
                                               int* height = nullptr);

}  // namespace tracetwin::drivers
