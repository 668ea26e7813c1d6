#include "tracetwin/sim/devices.hpp"

#include <stdexcept>

namespace tracetwin::sim {

CellConfig load_cell(hal::ConfigSection cell) {
  CellConfig c;
  c.model = cell.existing_file("model", "../models/cell.xml");
  cell.finish();
  return c;
}

namespace {
// Settings every simulated device reads. Later issues add to these; a key they do not read is
// reported by finish() as unknown, so a scenario can never carry a setting nobody uses.
void validate_tracker(hal::ConfigSection s, const hal::Scenario&) {
  s.number("rate_hz", 120.0, 1.0, 1000.0);  // thesis §2.1: Flex 13 at 120 FPS
  s.finish();
}

void validate_camera(hal::ConfigSection s, const hal::Scenario&) {
  // Defaults: Kinect v1, REFERENCE.md §2.
  const auto w = s.integer("width", 640, 16, 4096);
  const auto h = s.integer("height", 480, 16, 4096);
  s.number("fx", 580.0, 1.0, 1e5);
  s.number("fy", 580.0, 1.0, 1e5);
  s.number("cx", 0.5 * static_cast<double>(w) - 0.5, 0.0, static_cast<double>(w));
  s.number("cy", 0.5 * static_cast<double>(h) - 0.5, 0.0, static_cast<double>(h));
  const double zmin = s.number("min_depth_m", 0.5, 0.0, 100.0);
  const double zmax = s.number("max_depth_m", 4.5, 0.0, 100.0);
  if (zmax <= zmin) s.error("max_depth_m", "expected max_depth_m > min_depth_m");
  s.finish();
}

void validate_robot(hal::ConfigSection s, const hal::Scenario&) {
  s.finish();
}

[[noreturn]] void not_built(const std::string& what, const std::string& issue) {
  throw std::runtime_error("the simulated " + what + " is not built yet (" + issue +
                           "); this scenario validates but cannot run");
}
}  // namespace

void register_devices(hal::DeviceRegistry& registry) {
  registry.add_tracker(
      "sim", {"simulated optical tracker (six cameras, MuJoCo ray casts)", validate_tracker,
              [](const hal::DeviceContext&) -> std::unique_ptr<hal::Tracker> {
                not_built("tracker", "issue 4");
              }});
  registry.add_camera("sim",
                      {"simulated Kinect v1 (EGL depth render + noise model)", validate_camera,
                       [](const hal::DeviceContext&) -> std::unique_ptr<hal::DepthCamera> {
                         not_built("Kinect", "issue 5");
                       }});
  registry.add_robot("sim", {"simulated Motoman IA20 (MuJoCo position servos)", validate_robot,
                             [](const hal::DeviceContext&) -> std::unique_ptr<hal::Robot> {
                               not_built("robot", "issue 3");
                             }});
}

}  // namespace tracetwin::sim
