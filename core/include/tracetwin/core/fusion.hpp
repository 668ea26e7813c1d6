// Surface-assisted reconstruction (thesis eq. 6.13, Alg. 6.5.1–6.5.2; paper §III): the
// registered path fused with the scanned edge and faces, and what the scan says of the path
// (which stretches it confirms, whether it runs over a face). PCL stays in fusion.cpp.
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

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
