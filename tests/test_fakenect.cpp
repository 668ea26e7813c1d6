// The freenect driver against Debian's fakenect replay library (REFERENCE.md §6). Two steps,
// two processes: Fakenect.Dump writes the twin's Kinect frames as a fakenect recording (and
// the frames themselves); Fakenect.Replay* runs with LD_LIBRARY_PATH at fakenect's
// libfreenect and FAKENECT_PATH at the recording (CTest sets both), reads it back through
// the driver and compares.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tracetwin/drivers/freenect.hpp"
#include "wiring.hpp"

using namespace tracetwin;

namespace {
const std::string kDir = std::string(TRACETWIN_BINARY_DIR) + "/fakenect_dump";
constexpr int kFrames = 3;

std::string expected_file(int k) {
  return kDir + "/expected_" + std::to_string(k) + ".f32";
}
}  // namespace

TEST(Fakenect, Dump) {
  const auto registry = tools::make_registry();
  const auto ls = tools::load_and_validate(
      std::string(TRACETWIN_SOURCE_DIR) + "/scenarios/default.yaml", {}, registry);
  const auto devices = tools::make_devices(ls);
  const hal::CameraIntrinsics K = devices->camera->intrinsics();
  const drivers::FreenectSettings fs;  // the driver's defaults must describe the same camera
  ASSERT_EQ(K.fx, fs.intrinsics.fx);
  ASSERT_EQ(K.cx, fs.intrinsics.cx);
  ASSERT_EQ(K.cy, fs.intrinsics.cy);
  std::filesystem::remove_all(kDir);
  drivers::FakenectWriter w(kDir);
  for (int k = 0; k < kFrames; ++k) {
    const hal::DepthFrame f = devices->camera->capture();
    ASSERT_EQ(f.raw.size(), f.pixel_count());
    w.write_depth(f.raw, K.width, K.height);
    std::ofstream e(expected_file(k), std::ios::binary);
    e.write(reinterpret_cast<const char*>(f.depth_m.data()),
            static_cast<std::streamsize>(f.depth_m.size() * sizeof(float)));
    std::size_t valid = 0;
    for (auto v : f.valid) valid += v;
    EXPECT_GT(valid, f.pixel_count() / 4) << "the Kinect sees the workpiece";
  }
  EXPECT_EQ(w.frames(), kFrames);
}

TEST(Fakenect, ReplayEqualsTheDumpAndEndsCleanly) {
  // The replay library must be the one in use, not a real libfreenect finding no Kinect.
  std::ifstream maps("/proc/self/maps");
  std::stringstream all;
  all << maps.rdbuf();
  ASSERT_NE(all.str().find("fakenect/libfreenect"), std::string::npos)
      << "fakenect's libfreenect is not loaded: run through CTest (LD_LIBRARY_PATH)";
  ASSERT_NE(std::getenv("FAKENECT_PATH"), nullptr);

  drivers::FreenectCamera cam{drivers::FreenectSettings{}};
  std::ifstream index(kDir + "/INDEX.txt");
  std::string name;
  for (int k = 0; k < kFrames; ++k) {
    ASSERT_TRUE(std::getline(index, name));
    const hal::DepthFrame f = cam.capture();
    const std::vector<std::uint16_t> raw = drivers::read_fakenect_depth(kDir + "/" + name);
    EXPECT_EQ(f.raw, raw) << "frame " << k;
    std::vector<float> expected(f.pixel_count());
    std::ifstream e(expected_file(k), std::ios::binary);
    e.read(reinterpret_cast<char*>(expected.data()),
           static_cast<std::streamsize>(expected.size() * sizeof(float)));
    ASSERT_TRUE(e.good());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < expected.size(); ++i) differ += expected[i] != f.depth_m[i];
    EXPECT_EQ(differ, 0u) << "frame " << k << ": the driver's depth differs from the twin's";
    EXPECT_EQ(f.points.size(),
              static_cast<std::size_t>(std::count(f.valid.begin(), f.valid.end(), 1)));
  }
  EXPECT_THROW(cam.capture(), hal::EndOfStream);
}
