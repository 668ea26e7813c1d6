// `tracetwin dump fakenect`: the twin's Kinect written as a fakenect recording.
#pragma once

#include <iosfwd>
#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

/// frames > 0: that many captures where the robot stands at its start. frames == 0: the whole
/// pipeline runs in the twin (report in DIR/twin/) and every frame it captures is written, in
/// order, so a run on the freenect driver replays exactly those scans. Returns the exit code.
int dump_fakenect(const LoadedScenario& scenario, const std::string& dir, int frames,
                  std::ostream& out);

}  // namespace tracetwin::tools
