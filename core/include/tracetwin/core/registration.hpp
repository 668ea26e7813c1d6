// Path-to-surface registration (thesis §6.4) and surface-assisted reconstruction (eq. 6.13,
// Alg. 6.5.1–6.5.2; paper §III). PCL stays in registration.cpp.
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

/// Horn's closed-form absolute orientation (unit quaternion: the eigenvector of the largest
/// eigenvalue of his 4×4 matrix): T minimising Σ |T·from_i − to_i|². ≥ 3 pairs.
Eigen::Isometry3d horn_fit(const Points& from, const Points& to);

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
/// > 0) rigid (Besl–McKay with Horn's quaternion) from several initial transforms (identity and
/// ± initial_angle about the path's three principal axes through its centroid), the lowest
/// final RMS of those; the rigid result is kept when its RMS is below rotation_gain times the
/// translation-only one. Throws StageError("registration")
/// for fewer than 3 edge points or path points.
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

/// The share of the path's points that run over a scanned face: the surface points within
/// `radius_m` of the point lie in a plane (PCA: λ3 < 0.05 λ2, at least 10 of them) and reach
/// beyond radius_m / 2 on both sides of the path across it. A path along an edge has the
/// scanned face on one side only (or two faces meeting: no plane). Throws
/// StageError("registration") for fewer than 2 path points.
double share_over_face(const Points& path, const Points& surface, double radius_m);

/// How much of a path the scanned edge confirms: the share of its points with an edge point
/// within `radius_m`, and the longest run of points without one (arc lengths from the path's
/// start, m; empty when every point has one). Where a face beyond the edge was not seen, the
/// fused path is the demonstration's there.
struct EdgeCoverage {
  double share = 0.0;
  double gap_from_m = 0.0, gap_to_m = 0.0;
  /// Every run without an edge point, [from, to] in arc length along the path, in order.
  std::vector<std::pair<double, double>> gaps;
};
EdgeCoverage edge_coverage(const Points& path, const Points& edges, double radius_m);

/// The scan's word on the classification (§6.3): for each straight or circular segment of
/// `path` (the registered path-only reconstruction, indexed like `segments`), the edge points
/// within band_m of its points and within the span of its chord, leaving out those within
/// 2 band_m of a break point it shares with a neighbour (a corner's other leg lies near them),
/// and their line (circle) fit. A segment whose edge points (at
/// least 10) lie farther than max_rms_m RMS from that fit is not the line or arc the hand's
/// path was taken for (a wave's stretch within the hand's noise of a line): it comes back
/// Curved. Others come back as they are. Only the path points in [from, to) count (the
/// points the ends keep); each segment's figures are set (Segment::scan_*).
std::vector<Segment> segments_the_scan_confirms(
    const Points& path, const std::vector<Segment>& segments, const Points& edges, double band_m,
    double max_rms_m, std::size_t from = 0,
    std::size_t to = std::numeric_limits<std::size_t>::max());

/// `pipeline.reconstruct` for the surface-assisted variant.
struct SurfaceReconstructParams {
  double radius_m = 20e-3;  ///< r: N_P and N_S
  int degree = 2;
  /// 1: the path only; 0: the surface's structure only. The paper (§V, Fig. 8) weighs by the
  /// two sources' quality. After registration the hand's slow drift leaves the path ~0.5 mm off
  /// across the edge, the segment-wide line through the corner points ~0.25 mm: inverse-variance
  /// weights give α ≈ 0.25²/(0.25² + 0.5²) = 0.2; 0.25 leaves the hand a little more weight
  /// for a scan whose error is partly static (it does not average away along the edge).
  double alpha = 0.25;
  /// `hand_error_mm`: twice the hand's error across the edge that α is weighed for (0.5 mm
  /// above): a path farther than this from its scanned target (RMS over the path points
  /// within r) is off by more than the hand's noise explains, a slip or a part's end reached
  /// late, and α falls with the square of the ratio, as inverse-variance weights do: a hand
  /// 3 mm off keeps 2.8 % of its error, not 25 %. Within it α holds: the scan's own error (its
  /// hand-eye calibration's, along the camera's axis) is not smaller than the hand's there.
  /// 0: α the same everywhere.
  double hand_error_m = 1.0e-3;
  double beta = 1.0;   ///< the amount of reconstruction (as in ReconstructParams)
  int surface_k = 30;  ///< k nearest surface points when no edge is near
  /// `face_noise_sigmas`: over a face, the α share of the path's height above it is kept up to
  /// this many of the heights' robust spread (measured over the path's face points); a pen
  /// lifted or pressed farther (a user's mistake, paper §V) is not noise and goes back onto the
  /// face. 3: a Gaussian height beyond it is a 0.3 % event.
  double face_noise_sigmas = 3.0;
  /// `segment_fit`: a segment classified as a line or a circular arc (§6.3) takes its surface
  /// structure from one line or circle fitted to all the edge points along it rather than from
  /// local polynomials (r), which follow the scan's spatially correlated depth error (Kinect v1,
  /// REFERENCE.md §2) along the edge: corner points wander up to ±1 mm across a straight edge
  /// over stretches of a few centimetres, the correlation length of that error.
  bool segment_fit = true;
  double segment_band_m = 3e-3;  ///< `segment_band_mm`: edge points this close to the segment
  /// `confirm_band_mm` / `confirm_rms_mm` (segments_the_scan_confirms): a straight or circular
  /// segment stays one when the edge points within the band of it fit its line (circle) within
  /// the RMS. The band takes in a wave the hand's noise hid (a few mm). The RMS lies above the
  /// corner points' scatter about a straight edge, the Kinect's depth noise after averaging
  /// and its static part (REFERENCE.md sections 2 and 8), 0.13-0.32 mm over the straight
  /// segments of the scenario library at seeds 1-10 and of the generated table family, and
  /// below what a line costs on a curve the hand's path cannot tell from one: the wave slab's
  /// flank between crest and trough, within 1.4 mm RMS of a line in the hand's path, leaves
  /// its corner points 0.58-0.68 mm RMS from their line.
  double confirm_band_m = 5e-3;
  double confirm_rms_m = 0.45e-3;
  /// `edge_3d`: near edge points the path point moves toward the edge curve in both directions
  /// across the path (eq. 6.13 corrects along C_P^y only; C_P^z, out of the path's plane,
  /// keeps the hand's error: on an edge that is not a plane curve the hand's millimetre stays
  /// across the face below it, whatever the corner points say).
  bool edge_3d = true;
};

/// Eq. 6.13 for every path point: N_P the contiguous path points within r, N_S the edge points
/// within r (else the k nearest surface points); separate PCAs; f_P fitted in the path's
/// principal plane, f_S in the surface set's; p̃ = μ_P + C_Pˣ x̂ + C_Pʸ (α f_P(x̂) +
/// (1 − α) f_S(x̂_S)), x̂_S the point's coordinate along the surface set's first axis. f_S is
/// not extrapolated: its share fades to 0 beyond the extent of N_S along x̂_S. With `edge_3d`
/// the edge points' curve is fitted in both across coordinates and the point moves (1 − α) of
/// the way to it across the path. A point with edge points within 2r but fewer than needed
/// within r (a gap in them) keeps the path's own polynomial; nearest-surface-point fusion is
/// only for points away from any edge. Throws StageError("reconstruct") when the path is
/// shorter than r.
Points reconstruct_with_surface(const Points& path, const Points& edge_points,
                                const Points& surface_points,
                                const SurfaceReconstructParams& params);

/// Segment-wide fusion (`segment_fit`): for each straight or circular segment of `path` (the
/// registered path-only reconstruction, indexed like `segments`), the edge points within
/// segment_band of it and inside its extent get one line (circle) fit, refitted once without
/// the points beyond 3× the median residual; each path point becomes α·p + (1 − α)·(its
/// projection onto that fit), scaled by β. A break point shared by two fitted segments takes
/// the mean of both. Points of other segments, and of segments with fewer than 10 edge points
/// near or whose fit disagrees with the path's (direction > 10°, radius > 20 %), are taken from
/// `local` (reconstruct_with_surface's result). Returns how many segments were fitted in
/// `fitted` when given.
Points fuse_segments_with_edges(const Points& path, const std::vector<Segment>& segments,
                                const Points& edge_points, const Points& local,
                                const SurfaceReconstructParams& params, int* fitted = nullptr);

}  // namespace tracetwin::core
