// The real drivers' registration: "natnet" (tracker), "freenect" (camera), "motoros" (robot).
#pragma once

#include "tracetwin/hal/registry.hpp"

namespace tracetwin::drivers {
void register_devices(hal::DeviceRegistry& registry);
}  // namespace tracetwin::drivers
