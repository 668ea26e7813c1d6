#include "dump.hpp"

#include <filesystem>
#include <ostream>

#include "run.hpp"
#include "tracetwin/drivers/freenect.hpp"

namespace tracetwin::tools {

namespace {
// Passes frames through and writes each as a fakenect depth file.
class DumpingCamera final : public hal::DepthCamera {
 public:
  DumpingCamera(std::unique_ptr<hal::DepthCamera> inner, std::shared_ptr<drivers::FakenectWriter> w)
      : inner_(std::move(inner)), writer_(std::move(w)) {}
  hal::CameraIntrinsics intrinsics() const override { return inner_->intrinsics(); }
  hal::DepthFrame capture() override {
    hal::DepthFrame f = inner_->capture();
    if (f.raw.size() != f.pixel_count()) {
      throw std::runtime_error(
          "dump fakenect: the camera gives no 11-bit raw values (the twin's Kinect needs "
          "quantise: true)");
    }
    writer_->write_depth(f.raw, f.intrinsics.width, f.intrinsics.height);
    return f;
  }

 private:
  std::unique_ptr<hal::DepthCamera> inner_;
  std::shared_ptr<drivers::FakenectWriter> writer_;
};
}  // namespace

int dump_fakenect(const LoadedScenario& ls, const std::string& dir, int frames, std::ostream& out) {
  if (!ls.twin)
    throw std::invalid_argument("dump fakenect: the scenario must use the twin's camera");
  auto writer = std::make_shared<drivers::FakenectWriter>(dir);
  RunOptions opt;
  opt.wrap.camera = [&](std::unique_ptr<hal::DepthCamera> c) -> std::unique_ptr<hal::DepthCamera> {
    return std::make_unique<DumpingCamera>(std::move(c), writer);
  };
  int rc = 0;
  if (frames > 0) {
    const auto devices = make_devices(ls, opt.wrap);
    for (int k = 0; k < frames; ++k) devices->camera->capture();
  } else {
    rc = run_scenario(ls, (std::filesystem::path(dir) / "twin").string(), opt);
  }
  out << "dump fakenect: " << writer->frames() << " depth frame(s) in " << dir
      << " (replay: LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect FAKENECT_PATH=" << dir
      << ")\n";
  return rc == 2 ? 2 : 0;
}

}  // namespace tracetwin::tools
