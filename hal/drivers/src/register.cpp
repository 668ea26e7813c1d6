#include "tracetwin/drivers/register.hpp"

#include "tracetwin/drivers/freenect.hpp"
#include "tracetwin/drivers/motoros.hpp"
#include "tracetwin/drivers/natnet.hpp"

namespace tracetwin::drivers {

void register_devices(hal::DeviceRegistry& registry) {
  registry.add_tracker(
      "natnet", {"OptiTrack Motive over NatNet 3.x/4.x (UDP, unicast or multicast)",
                 [](hal::ConfigSection s, const hal::Scenario&) { load_natnet_settings(s); },
                 [](const hal::DeviceContext& c) -> std::unique_ptr<hal::Tracker> {
                   return std::make_unique<NatNetTracker>(load_natnet_settings(c.device.settings));
                 }});
  registry.add_camera(
      "freenect",
      {"Kinect v1 through libfreenect (or fakenect's replay library)",
       [](hal::ConfigSection s, const hal::Scenario&) { load_freenect_settings(s); },
       [](const hal::DeviceContext& c) -> std::unique_ptr<hal::DepthCamera> {
         return std::make_unique<FreenectCamera>(load_freenect_settings(c.device.settings));
       }});
  registry.add_robot(
      "motoros", {"Motoman controller over MotoROS simple_message (TCP 50240/50241)",
                  [](hal::ConfigSection s, const hal::Scenario&) { load_motoros_settings(s); },
                  [](const hal::DeviceContext& c) -> std::unique_ptr<hal::Robot> {
                    return std::make_unique<MotoRosRobot>(load_motoros_settings(c.device.settings));
                  }});
}

}  // namespace tracetwin::drivers
