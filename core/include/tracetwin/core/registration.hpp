// Path-to-surface registration (thesis §6.4): the demonstrated path moved onto the scanned
// edge. The fusion of the two is fusion.hpp. PCL stays in the .cpp files.
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

/// `pipeline.registration`.
struct RegistrationParams {
  int max_iterations = 60;
  double initial_angle_rad = 5.0 * M_PI / 180.0;  ///< `initial_angle_deg`: the extra starts turn
                                                  ///< the path by ± this about its axes
  double max_pair_distance_m = 20e-3;  ///< `max_pair_distance_mm`: farther pairs are ignored
  /// `accept_rms_mm` (pipeline): a registration ending with a larger RMS is not applied.
  double accept_rms_m = 1.5e-3;
  /// `max_move_mm` (pipeline): a registration that moves any path point farther than this is
  /// refused. The calibrations put the path and the scan within a few millimetres of each
  /// other (pen tip 0.3-1 mm, scanner mount 1-2 mm before hand-eye calibration, Kinect depth
  /// bias about 3 mm: REFERENCE.md section 8); a larger move is a wrong match, not a correction.
  double max_move_m = 10e-3;
  /// `suspect_move_mm` (pipeline): an accepted registration that moves a path point farther
  /// than this says a calibration is off (a warning naming them). After calibration the pen's
  /// tip is good to ~0.1-0.3 mm and a depth camera's hand-eye mount to ~0.5 mm (REFERENCE.md
  /// section 8): three times their root sum square is 1.75 mm. Over 32 calibrated twin runs (8
  /// scenarios, seeds 42 and 1-3) the largest move was 1.24 mm; the Kinect mount 0.5° off
  /// uncalibrated moved it 6.1 mm.
  double suspect_move_m = 1.75e-3;
  bool direction_space = false;  ///< `method: direction`: rotation in direction space (§6.4)
  /// `method: none`: no path-to-edge registration (a path over a face has no edge to register
  /// to); the scan and the path meet in the tracker frame through the calibrations alone.
  bool none = false;
  double direction_window_m = 4e-3;  ///< `direction_window_mm`: ± arc length for path tangents
  bool direction_polish = true;      ///< `direction_polish`: a location-space ICP from the result
  /// `rotation_gain`: the location-space ICP is run translation-only (from the identity) and
  /// rigid (all starts); the rigid result is kept only when its RMS is below this times the
  /// translation-only one (1: the lower wins; 0: never turn). A straight edge cannot fix a turn
  /// about itself and noisy corner points let a free turn fit them, while the calibrations put
  /// path and scan in one frame to about 0.1°: a free turn fitted to the corner points' noise
  /// lowers the RMS by a third and moves the path's ends by as much as it gains; a real
  /// misalignment of a few degrees brings the RMS down by far more than half.
  double rotation_gain = 0.5;
  /// `max_turn_deg`: the rigid ICP's result is kept only when it turns the path by at most
  /// this. After calibration the scanner's mount is good to ~0.1-0.3° and the tracker and pen
  /// to far less (REFERENCE.md section 8): three times the larger figure is 1°. A larger turn
  /// is the path sliding along an edge that looks the same when turned (a circle about its
  /// axis: 3° about a 75 mm rim's axis slides the path 4 mm along it) or a wrong match, not a
  /// correction.
  double max_turn_rad = 1.0 * M_PI / 180.0;
  /// The rigid ICP's starts: the identity and ± initial_angle about the path's three axes
  /// (true), or the identity alone (false: scan merging, whose start is the tracked pose).
  bool turned_starts = true;
  /// An ICP stops when its RMS changes by less than this between iterations (or after
  /// max_iterations).
  double convergence_m = 1e-9;
};

struct PathRegistration {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< T·path ≈ edge
  double rms_m = 0.0;                                   ///< of the kept pairs at the end
  double translation_rms_m = 0.0;  ///< the translation-only ICP's (location space)
  bool turned = false;             ///< the rigid ICP was kept (rotation_gain)
  int starts = 0;                  ///< initial transforms tried
  int best_start = 0;
};

/// ICP of the path to the edge points: translation-only from the identity, and (rotation_gain
/// > 0) rigid (Besl–McKay, each step a least-squares rigid fit, hal::rigid_fit) from several
/// initial transforms (identity and ± initial_angle about the path's three principal axes through
/// its centroid), the lowest final RMS of those; the rigid result is kept when its RMS is below
/// rotation_gain times the translation-only one. Throws StageError("registration") for fewer than 3
/// edge points or path points.
PathRegistration register_path(const Points& path, const Points& edge_points,
                               const RegistrationParams& params);
/// The same with every start composed after `initial` (a coarse alignment found otherwise).
PathRegistration register_path(const Points& path, const Points& edge_points,
                               const RegistrationParams& params, const Eigen::Isometry3d& initial);

/// Whether a registration may be applied to the path, and why not.
struct RegistrationVerdict {
  bool accepted = false;
  double max_move_m = 0.0;  ///< the farthest any path point moves under T
  std::string reason;       ///< why it was refused ("" when accepted)
  /// Accepted, but it moves the path farther than suspect_move_m: the scan and the
  /// demonstrated path disagree more than their calibrations allow (`suspect` says how).
  std::string suspect;
};
/// Accepted when its RMS is within accept_rms_m and no path point moves farther than
/// max_move_m (a turn about the path's own axis moves none: a straight edge leaves it free).
RegistrationVerdict judge_registration(const PathRegistration& r, const Points& path,
                                       const RegistrationParams& params);

/// Unit tangent at every path point: the chord between the points ±`half_window_m` of arc
/// length away (clipped at the ends). Throws StageError("registration") for < 2 points.
std::vector<Eigen::Vector3d> path_directions(const Points& path, double half_window_m);

/// The direction-space registration (thesis §6.4, Fig. 6.7): the path's tangents and the
/// surface's edge directions (d_s = n × c, cloud.hpp edge_directions) are points on the unit
/// sphere (a direction and its opposite are the same line, so both signs of d_s are used);
/// outliers among the surface directions are removed (fewer than 5 neighbours within c·σ of
/// the 5th-neighbour distances, c = 2); a rotation-only ICP on the sphere (Kabsch, no
/// centring) from the same starts as register_path gives R, turning the path about its
/// centroid; the translation then comes from a translation-only ICP to the edge points. The
/// rotation is invariant to any offset between the sets, so a large shift does not trap it.
/// With direction_polish, register_path (all its starts) refines the result from there.
/// A straight path (tangents in one cluster) cannot fix a turn about itself: the smallest
/// rotation between the mean directions is used (Rodrigues), as for straight lines. Throws
/// StageError("registration") for fewer than 3 edge points / directions or a size mismatch.
PathRegistration register_path_directions(const Points& path, const Points& edge_points,
                                          const std::vector<Eigen::Vector3d>& edge_directions,
                                          const RegistrationParams& params);

/// Distances from each point of `a` to its nearest point of `b`: {rms, median}. Throws
/// StageError("registration") when b is empty.
std::pair<double, double> nearest_distances(const Points& a, const Points& b);

}  // namespace tracetwin::core
