// Depth images as files (OpenCV stays in images.cpp).
#pragma once

#include <string>

#include "tracetwin/hal/types.hpp"

namespace tracetwin::tools {

/// 16-bit PNG of depth in millimetres (0 = invalid). Throws std::runtime_error naming the path.
void write_depth_png16(const hal::DepthFrame& frame, const std::string& path);
/// Colour-mapped 8-bit preview (near = red, far = blue over the valid range; invalid black).
void write_depth_preview(const hal::DepthFrame& frame, const std::string& path);

}  // namespace tracetwin::tools
