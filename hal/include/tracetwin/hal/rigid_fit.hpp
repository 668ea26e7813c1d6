// Least-squares rigid transform between corresponding point sets: Eigen::umeyama without
// scale (Umeyama 1991; the same optimum as Horn's quaternion method). Shared by the simulated
// tracker, the calibrations and the registration.
#pragma once

#include <vector>

#include <Eigen/Geometry>

namespace tracetwin::hal {

/// T minimising Σ |T·from_i − to_i|². Needs ≥ 3 non-collinear pairs for a unique rotation;
/// throws std::invalid_argument for fewer than 3 pairs or mismatched sizes.
Eigen::Isometry3d rigid_fit(const std::vector<Eigen::Vector3d>& from,
                            const std::vector<Eigen::Vector3d>& to);

}  // namespace tracetwin::hal
