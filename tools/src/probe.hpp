#pragma once

#include <ostream>
#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

/// `tracetwin probe robot`: joints, absolute accuracy over the table, IK rate, real-time factor.
int probe_robot(const LoadedScenario& scenario, std::ostream& out);

/// `tracetwin probe camera`: the Kinect over the workpiece: captures per second (render +
/// error model), valid fraction, median depth; with `out_dir`, the last frame as PNGs.
int probe_camera(const LoadedScenario& scenario, const std::string& out_dir, std::ostream& out);

}  // namespace tracetwin::tools
