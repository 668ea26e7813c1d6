// Creating devices by driver name from config. Each implementation registers its drivers
// (sim::register_devices, the real drivers, replay), so adding a driver never touches core/.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "tracetwin/hal/depth_camera.hpp"
#include "tracetwin/hal/robot.hpp"
#include "tracetwin/hal/scenario.hpp"
#include "tracetwin/hal/tracker.hpp"

namespace tracetwin::hal {

/// Objects several devices of one run share (the simulated world, a network session), keyed
/// by name and created on first use.
class SharedResources {
 public:
  template <class T, class Make>
  std::shared_ptr<T> get_or_create(const std::string& key, Make make) {
    auto it = items_.find(key);
    if (it == items_.end()) {
      std::shared_ptr<T> made = make();
      items_[key] = made;
      return made;
    }
    return std::static_pointer_cast<T>(it->second);
  }

 private:
  std::map<std::string, std::shared_ptr<void>> items_;
};

/// What a driver's factory gets.
struct DeviceContext {
  const Scenario& scenario;
  const DeviceConfig& device;
  SharedResources& shared;
};

template <class Device>
struct Driver {
  std::string description;
  /// Reads and validates the driver's settings (all keys, then finish()); problems go to the
  /// section's diagnostics. Used by `tracetwin check` without opening any device.
  std::function<void(ConfigSection settings, const Scenario& scenario)> validate;
  std::function<std::unique_ptr<Device>(const DeviceContext&)> create;
};

class UnknownDriverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DeviceRegistry {
 public:
  void add_tracker(const std::string& name, Driver<Tracker> d) { trackers_[name] = std::move(d); }
  void add_camera(const std::string& name, Driver<DepthCamera> d) { cameras_[name] = std::move(d); }
  void add_robot(const std::string& name, Driver<Robot> d) { robots_[name] = std::move(d); }

  std::vector<std::string> tracker_drivers() const { return names(trackers_); }
  std::vector<std::string> camera_drivers() const { return names(cameras_); }
  std::vector<std::string> robot_drivers() const { return names(robots_); }

  /// Validates the three device sections of a scenario; an unknown driver is an issue that
  /// lists the known ones.
  void validate(const Scenario& scenario) const;

  std::unique_ptr<Tracker> create_tracker(const Scenario& s, SharedResources& shared) const;
  /// A tracker section nested in another driver's (a mixed tracker's `real:`).
  void validate_tracker(const Scenario& s, const DeviceConfig& device) const;
  std::unique_ptr<Tracker> create_tracker(const Scenario& s, const DeviceConfig& device,
                                          SharedResources& shared) const;
  std::unique_ptr<DepthCamera> create_camera(const Scenario& s, SharedResources& shared) const;
  std::unique_ptr<Robot> create_robot(const Scenario& s, SharedResources& shared) const;

 private:
  template <class D>
  static std::vector<std::string> names(const std::map<std::string, D>& m) {
    std::vector<std::string> out;
    for (const auto& kv : m) out.push_back(kv.first);
    return out;
  }
  std::map<std::string, Driver<Tracker>> trackers_;
  std::map<std::string, Driver<DepthCamera>> cameras_;
  std::map<std::string, Driver<Robot>> robots_;
};

}  // namespace tracetwin::hal
