// Where the face a path runs on ends beside it: the edge of a part whose other face the scanner
// could not see (it faces away from the robot, out of any reachable view's sight).
#pragma once

#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core {

/// `pipeline.cloud.boundary_*`.
struct FaceBoundaryParams {
  /// `boundary`: where no corner point lies near the path, the edge is taken where the scanned
  /// face beside the path ends (false: such a stretch has no edge point, and a path with none
  /// goes on path-only). Off by default: a scanned face ends 0.7-1.9 mm inside its true edge
  /// depending on the view (test_kinect), more than a calibrated cell's path-only error.
  bool enabled = false;
  /// `boundary_gap_mm`: a path point with no corner point this close is in a stretch the
  /// two-face corners do not cover. Corner points lie about one voxel (≈ 1 mm) apart along a
  /// seen edge; 5 mm is a gap no seen edge leaves.
  double gap_m = 5e-3;
  /// `boundary_radius_mm`: the face is looked for within this of the path point: wider than
  /// the hand's error across the edge (REFERENCE.md §4: RMS 0.5-1.5 mm, max 2-5 mm) with room
  /// for the face's extent on its own side.
  double radius_m = 10e-3;
  /// `boundary_inset_samples`: how far inside its true border a scanned face ends, in the
  /// face's point spacings: the depth camera loses the pixel at a step's near side (block
  /// matching straddles the step), the outlier removal the one-sided outermost sample, and a
  /// sampled face's last point lies half a spacing inside.
  double inset_samples = 2.5;
};

/// The points where the face ends beside the path.
struct FaceBoundary {
  Points points;
  double spacing_m = 0.0;  ///< the faces' point spacing there (median), which sets the inset
};

/// For each path point with no point of `corners` within gap_m: the cloud's points within
/// radius_m on the face the point lies on (normals within 20° of the nearest point's, within
/// 2 mm of its plane), in a slab ± 2 mm along the path. Where they reach the window's rim on
/// one side across the path and end within it on the other, the face ends there: the point on
/// the face's plane inset_samples point spacings beyond its outermost point. Points in path
/// order.
FaceBoundary face_boundary_points(const Points& path, const SurfaceCloud& cloud,
                                  const Points& corners, const FaceBoundaryParams& params);

}  // namespace tracetwin::core
