// Calibrations that core computes from device measurements.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/hal/types.hpp"

namespace tracetwin::core {

/// Pivot calibration of the teaching pen (thesis §4.2): the operator turns the pen about its
/// fixed tip; each valid pose T_i satisfies R_i·o + t_i = c for the tip offset o (pen frame)
/// and the pivot point c (tracker frame). Linear least squares, made robust to partly hidden
/// markers (their biased centroids skew single samples): samples whose mean marker error is
/// over 3× the median are left out, then the fit is repeated twice without the samples whose
/// residual exceeds 3× the median residual.
struct PivotCalibration {
  Eigen::Vector3d tip_offset = Eigen::Vector3d::Zero();   ///< in the pen's body frame, m
  Eigen::Vector3d pivot_point = Eigen::Vector3d::Zero();  ///< in the tracker frame, m
  double rms_residual_m = 0.0;                            ///< RMS of |R_i·o + t_i − c|
  double max_residual_m = 0.0;
  std::size_t samples = 0;   ///< valid samples used
  std::size_t rejected = 0;  ///< valid samples left out as outliers
};
/// Throws StageError("pivot calibration") with fewer than 10 valid samples or when the
/// rotations span too little (under 10°) to determine the offset.
PivotCalibration pivot_calibrate(const std::vector<hal::RigidBodySample>& samples);

}  // namespace tracetwin::core
