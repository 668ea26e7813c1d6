// Where the twin's operator does what the guided procedure asks (world frame, metres). The
// same for `run`, `calibrate` and the emulators, so their takes match.
#pragma once

#include <cmath>

#include <Eigen/Geometry>

#include "tracetwin/sim/operator.hpp"

namespace tracetwin::tools::twin_operator {

/// The pen lies beside the table while no take asks for it.
inline Eigen::Vector3d pen_away() { return {0.35, 0.75, 0.45}; }
/// Pivot calibration: the tip set on the table beside the workpiece, turned for 8 s through a
/// 30° cone (pivot_calibrate wants at least 10°).
inline void pivot(sim::Operator& op) {
  op.pivot(Eigen::Vector3d(0.55, 0.25, 0.30), 8.0, 30.0 * M_PI / 180.0);
}

}  // namespace tracetwin::tools::twin_operator
