#include "tracetwin/drivers/freenect.hpp"

#include <libfreenect.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tracetwin::drivers {

FreenectSettings load_freenect_settings(hal::ConfigSection s) {
  FreenectSettings f;
  auto& K = f.intrinsics;
  f.index = static_cast<int>(s.integer("index", f.index, 0, 16));
  hal::read_intrinsics(s, K);
  if (K.width != 640 || K.height != 480)
    s.error("width", "libfreenect's depth stream is 640x480 (the medium resolution)");
  f.baseline_m = 1e-3 * s.number("baseline_mm", 1e3 * f.baseline_m, 1.0, 500.0);
  f.doff = s.number("doff", f.doff, 100.0, 5000.0);
  f.timeout_s = s.number("timeout_s", f.timeout_s, 0.01, 600.0);
  s.finish();
  return f;
}

void raw_to_depth(const std::vector<std::uint16_t>& raw, const FreenectSettings& s,
                  hal::DepthFrame& f) {
  const auto& K = s.intrinsics;
  const std::size_t N = static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height);
  if (raw.size() != N) {
    throw std::runtime_error("freenect: a depth frame of " + std::to_string(raw.size()) +
                             " values, expected " + std::to_string(N));
  }
  const double bf8 = 8.0 * s.baseline_m * K.fx;
  f.intrinsics = K;
  f.raw = raw;
  f.depth_m.assign(N, 0.0f);
  f.valid.assign(N, 0);
  for (std::size_t i = 0; i < N; ++i) {
    const int r = raw[i] & 0x7ff;
    if (r >= 2047 || r >= s.doff) continue;
    const double z = bf8 / (s.doff - r);
    if (z < K.min_depth_m || z > K.max_depth_m) continue;
    f.depth_m[i] = static_cast<float>(z);
    f.valid[i] = 1;
  }
  f.derive_from_depth_m();
}

struct FreenectCamera::Impl {
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;
  std::vector<std::uint16_t> buffer;
  std::vector<std::uint16_t> latest;
  std::uint32_t timestamp = 0;
  bool fresh = false;
  static void on_depth(freenect_device* dev, void* depth, std::uint32_t timestamp) {
    auto* self = static_cast<Impl*>(freenect_get_user(dev));
    const auto* d = static_cast<const std::uint16_t*>(depth);
    self->latest.assign(d, d + self->buffer.size());
    self->timestamp = timestamp;
    self->fresh = true;
  }
};

FreenectCamera::FreenectCamera(const FreenectSettings& settings)
    : impl_(std::make_unique<Impl>()), settings_(settings) {
  if (freenect_init(&impl_->ctx, nullptr) < 0)
    throw std::runtime_error("freenect: freenect_init failed");
  freenect_select_subdevices(impl_->ctx, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(impl_->ctx);
  if (n <= settings_.index) {
    freenect_shutdown(impl_->ctx);
    throw std::runtime_error("freenect: Kinect " + std::to_string(settings_.index) +
                             " not found (" + std::to_string(n) + " connected)");
  }
  if (freenect_open_device(impl_->ctx, &impl_->dev, settings_.index) < 0) {
    freenect_shutdown(impl_->ctx);
    throw std::runtime_error("freenect: cannot open Kinect " + std::to_string(settings_.index) +
                             " (permissions on the USB device?)");
  }
  const freenect_frame_mode mode =
      freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
  if (!mode.is_valid || mode.width != 640 || mode.height != 480 ||
      freenect_set_depth_mode(impl_->dev, mode) < 0) {
    freenect_close_device(impl_->dev);
    freenect_shutdown(impl_->ctx);
    throw std::runtime_error("freenect: the 640x480 11-bit depth mode is not available");
  }
  impl_->buffer.assign(640 * 480, 0);
  freenect_set_user(impl_->dev, impl_.get());
  freenect_set_depth_buffer(impl_->dev, impl_->buffer.data());
  freenect_set_depth_callback(impl_->dev, &Impl::on_depth);
  if (freenect_start_depth(impl_->dev) < 0) {
    freenect_close_device(impl_->dev);
    freenect_shutdown(impl_->ctx);
    throw std::runtime_error("freenect: cannot start the depth stream");
  }
}

FreenectCamera::~FreenectCamera() {
  if (impl_->dev) {
    freenect_stop_depth(impl_->dev);
    freenect_close_device(impl_->dev);
  }
  if (impl_->ctx) freenect_shutdown(impl_->ctx);
}

hal::DepthFrame FreenectCamera::capture() {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(settings_.timeout_s);
  impl_->fresh = false;
  while (!impl_->fresh) {
    if (freenect_process_events(impl_->ctx) < 0)
      throw hal::EndOfStream("freenect: the depth stream ended (end of the recording)");
    if (!impl_->fresh && std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("freenect: no depth frame within " +
                               std::to_string(settings_.timeout_s) + " s");
    }
  }
  hal::DepthFrame f;
  f.time_s = impl_->timestamp / 60e6;  // the Kinect's 60 MHz frame clock (libfreenect)
  raw_to_depth(impl_->latest, settings_, f);
  return f;
}

FakenectWriter::FakenectWriter(const std::string& dir) : dir_(dir) {
  std::filesystem::create_directories(dir_);
  std::ofstream(std::filesystem::path(dir_) / "INDEX.txt", std::ios::trunc);
}

void FakenectWriter::write_depth(const std::vector<std::uint16_t>& raw, int width, int height) {
  if (raw.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("fakenect: raw frame size does not match width x height");
  char name[96];
  // Wall-clock times 1/30 s apart from an arbitrary epoch: fakenect sleeps their differences.
  const double t = 1000.0 + frames_ / 30.0;
  const auto stamp = static_cast<unsigned>(frames_) * 2000000u;  // 60 MHz ticks per 1/30 s
  std::snprintf(name, sizeof name, "d-%f-%u.pgm", t, stamp);
  const auto path = std::filesystem::path(dir_) / name;
  std::ofstream out(path, std::ios::binary);
  out << "P5 " << width << " " << height << " 65535\n";
  out.write(reinterpret_cast<const char*>(raw.data()),
            static_cast<std::streamsize>(raw.size() * sizeof(std::uint16_t)));
  if (!out) throw std::runtime_error("fakenect: cannot write " + path.string());
  std::ofstream index(std::filesystem::path(dir_) / "INDEX.txt", std::ios::app);
  index << name << "\n";
  if (!index) throw std::runtime_error("fakenect: cannot append to " + dir_ + "/INDEX.txt");
  ++frames_;
}

std::vector<std::uint16_t> read_fakenect_depth(const std::string& file, int* width, int* height) {
  std::ifstream in(file, std::ios::binary);
  std::string magic;
  int w = 0, h = 0, maxv = 0;
  if (!(in >> magic >> w >> h >> maxv) || magic != "P5" || w <= 0 || h <= 0) {
    throw std::runtime_error("fakenect: " + file + " is not a P5 depth file");
  }
  in.get();  // the newline after the header
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 2));
  if (!in) throw std::runtime_error("fakenect: " + file + " is truncated");
  if (width) *width = w;
  if (height) *height = h;
  return raw;
}

}  // namespace tracetwin::drivers
