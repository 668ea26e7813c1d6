#include "tracetwin/hal/registry.hpp"

namespace tracetwin::hal {

namespace {
template <class D>
const D* find_driver(const std::map<std::string, D>& table, const DeviceConfig& dev) {
  auto it = table.find(dev.driver);
  return it == table.end() ? nullptr : &it->second;
}

template <class D>
std::string known_list(const std::map<std::string, D>& table) {
  std::string list;
  for (const auto& kv : table) list += (list.empty() ? "" : ", ") + kv.first;
  return list.empty() ? "(none registered)" : list;
}

template <class D>
void validate_one(const std::map<std::string, D>& table, const Scenario& s,
                  const DeviceConfig& dev) {
  if (dev.driver.empty()) return;  // already reported as missing
  const D* d = find_driver(table, dev);
  if (!d) {
    dev.settings.error("driver", "unknown " + dev.kind + " driver '" + dev.driver +
                                     "': expected one of " + known_list(table));
    return;
  }
  if (d->validate) d->validate(dev.settings, s);
}

template <class Device, class D>
std::unique_ptr<Device> create_one(const std::map<std::string, D>& table, const Scenario& s,
                                   const DeviceConfig& dev, SharedResources& shared) {
  const D* d = find_driver(table, dev);
  if (!d) {
    throw UnknownDriverError(s.file + ": " + dev.settings.path() + ".driver: unknown " + dev.kind +
                             " driver '" + dev.driver + "': expected one of " + known_list(table));
  }
  return d->create(DeviceContext{s, dev, shared});
}
}  // namespace

void DeviceRegistry::validate(const Scenario& scenario) const {
  validate_one(trackers_, scenario, scenario.tracker);
  validate_one(cameras_, scenario, scenario.camera);
  validate_one(robots_, scenario, scenario.robot);
}

std::unique_ptr<Tracker> DeviceRegistry::create_tracker(const Scenario& s,
                                                        SharedResources& shared) const {
  return create_one<Tracker>(trackers_, s, s.tracker, shared);
}
void DeviceRegistry::validate_tracker(const Scenario& s, const DeviceConfig& device) const {
  validate_one(trackers_, s, device);
}
std::unique_ptr<Tracker> DeviceRegistry::create_tracker(const Scenario& s,
                                                        const DeviceConfig& device,
                                                        SharedResources& shared) const {
  return create_one<Tracker>(trackers_, s, device, shared);
}
std::unique_ptr<DepthCamera> DeviceRegistry::create_camera(const Scenario& s,
                                                           SharedResources& shared) const {
  return create_one<DepthCamera>(cameras_, s, s.camera, shared);
}
std::unique_ptr<Robot> DeviceRegistry::create_robot(const Scenario& s,
                                                    SharedResources& shared) const {
  return create_one<Robot>(robots_, s, s.robot, shared);
}

}  // namespace tracetwin::hal
