#include "images.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace tracetwin::tools {

namespace {
void check_size(const hal::DepthFrame& f, const std::string& path) {
  if (f.depth_mm.size() != f.pixel_count()) {
    throw std::runtime_error("cannot write " + path + ": the frame has no millimetre depth image");
  }
}
}  // namespace

void write_depth_png16(const hal::DepthFrame& f, const std::string& path) {
  check_size(f, path);
  const cv::Mat img(f.intrinsics.height, f.intrinsics.width, CV_16UC1,
                    const_cast<std::uint16_t*>(f.depth_mm.data()));
  if (!cv::imwrite(path, img)) throw std::runtime_error("cannot write " + path);
}

void write_depth_preview(const hal::DepthFrame& f, const std::string& path) {
  check_size(f, path);
  std::uint16_t lo = std::numeric_limits<std::uint16_t>::max(), hi = 0;
  for (auto d : f.depth_mm) {
    if (d == 0) continue;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  cv::Mat gray(f.intrinsics.height, f.intrinsics.width, CV_8UC1, cv::Scalar(0));
  const double span = hi > lo ? static_cast<double>(hi - lo) : 1.0;
  for (std::size_t i = 0; i < f.depth_mm.size(); ++i) {
    const auto d = f.depth_mm[i];
    gray.data[i] = d == 0 ? 0 : static_cast<std::uint8_t>(255.0 - 254.0 * (d - lo) / span);
  }
  cv::Mat colour;
  cv::applyColorMap(gray, colour, cv::COLORMAP_JET);
  colour.setTo(cv::Scalar(0, 0, 0), gray == 0);
  if (!cv::imwrite(path, colour)) throw std::runtime_error("cannot write " + path);
}

}  // namespace tracetwin::tools
