#pragma once

#include <ostream>

#include "wiring.hpp"

namespace tracetwin::tools {

/// `tracetwin probe robot`: joints, absolute accuracy over the table, IK rate, real-time factor.
int probe_robot(const LoadedScenario& scenario, std::ostream& out);

}  // namespace tracetwin::tools
