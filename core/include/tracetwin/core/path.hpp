// From rigid-body samples of the teaching pen to a clean, segmented, classified path
// (thesis §4.2–§4.3, §6.2, §6.3, §6.5; paper §III with α = 1).
#pragma once

#include <string>
#include <vector>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/kalman.hpp"
#include "tracetwin/hal/types.hpp"

namespace tracetwin::core {

/// Tip positions in the tracker frame: tip = T_tracker_pen · tip_offset (offset in the pen's
/// body frame, from pivot calibration). Invalid samples stay in the sequence as gaps, and so do
/// samples whose mean marker error is over 3× the take's median (a reflection taken for a
/// marker, a half-hidden one: the pose is off by millimetres while still "valid").
std::vector<TipSample> tip_path(const std::vector<hal::RigidBodySample>& pen,
                                const Eigen::Vector3d& tip_offset_pen);

/// Resampling in space (thesis §6.2): from the first point, each new point is where the path
/// first leaves the sphere of radius `spacing_m` around the previous new point (on the segment
/// that crosses it), so consecutive points are `spacing_m` apart. The last input point is
/// kept as the end, so the final interval is in (0, spacing_m]. Throws StageError("resample")
/// for an empty path or a spacing <= 0.
Points resample(const Points& path, double spacing_m);

/// Segmentation (thesis §6.3), `pipeline.segment`.
struct SegmentParams {
  enum class Method { Differentiation, Pca };
  Method method = Method::Differentiation;
  /// Differentiation: the direction at point i is the chord to the point `baseline_m` ahead;
  /// a break is where the incoming and outgoing chords' dot product falls below `min_dot`.
  double baseline_m = 8e-3;  ///< `baseline_mm`
  double min_dot = 0.9;      ///< `min_dot`: cos 25.8°, so a 30° corner breaks while a Ø50 mm
                             ///< arc (18° over the 8 mm baseline) does not
  /// PCA: FVE = λ1/(λ1+λ2) of the neighbours within `fve_radius_m`; breaks at its minima
  /// below `fve_threshold` (eq. 6.3).
  double fve_radius_m = 10e-3;     ///< `fve_radius_mm`
  double fve_threshold = 0.9;      ///< `fve_threshold`
  double min_segment_m = 10e-3;    ///< `min_segment_mm`: no segment shorter than this
  double refine_window_m = 25e-3;  ///< `refine_window_mm`: lines fitted on each side of a
                                   ///< break to place it at the corner
};

enum class SegmentClass { Straight, CircularArc, Curved };
std::string to_string(SegmentClass c);

struct Segment {
  std::size_t first = 0;  ///< index of the first point (a break point is shared by both sides)
  std::size_t last = 0;   ///< index of the last point, inclusive
  SegmentClass kind = SegmentClass::Curved;
  // Classification figures (thesis §6.3).
  double fve2 = 0.0;          ///< λ2/(λ1+λ2) of the whole segment
  double line_rms_m = 0.0;    ///< RMS residual of the line fit
  double circle_rms_m = 0.0;  ///< RMS residual of the circle fit (inf if none fits)
  LineFit line;
  CircleFit circle;
  /// The scanned edge's word (segments_the_scan_confirms): how many edge points lie along the
  /// segment, their RMS about their own line (circle), and the largest offset of their mean
  /// from that fit over any stretch of `confirm_bin_mm` along it (-1 where not checked).
  std::size_t scan_points = 0;
  double scan_rms_m = -1.0;
  double scan_offset_m = -1.0;
  std::size_t size() const { return last - first + 1; }
};

/// Break points (indices into `path`), refined to the corner, in increasing order.
/// `indicator` (optional) receives the per-point indicator: the dot product (differentiation)
/// or the FVE (PCA), 1 where undefined.
std::vector<std::size_t> find_breaks(const Points& path, const SegmentParams& params,
                                     std::vector<double>* indicator = nullptr);

/// Classification (thesis §6.3), `pipeline.classify`.
struct ClassifyParams {
  /// FVE test: FVE₂ = λ2/(λ1+λ2) below this says straight.
  double fve2_max = 2e-3;  ///< `fve2_max`
  /// Residual test: the line fits (RMS below `line_fit_max_mm`, the hand's error level) and
  /// not clearly worse than the circle (line RMS < ratio · circle RMS) says straight. A segment
  /// that neither function fits is curved, as in the thesis.
  double line_circle_ratio = 1.6;  ///< `line_circle_ratio`
  double line_fit_max_m = 1.5e-3;  ///< `line_fit_max_mm`
  /// A segment that is not straight is a circular arc when the circle fits within the hand's
  /// error level: RMS below `circle_rms_max_mm` and below `circle_rms_ratio` · radius.
  double circle_rms_max_m = 1.5e-3;  ///< `circle_rms_max_mm`
  double circle_rms_ratio = 0.03;    ///< `circle_rms_ratio`
  /// `merge_collinear_deg`: neighbouring straight segments whose directions differ by less
  /// than this are one segment when the line through both passes the residual test (0: off).
  /// The hand's wobble breaks a straight edge now and then: the break test sees a local 8 mm
  /// chord turn by its 25.8° (segment.min_dot 0.9), while lines fitted over the two sides of a
  /// real corner that sharp differ by about as much. Half of it, 12.9°: the sides of a false
  /// break differ only by the hand's drift over their length (1 mm over 40 mm is 1.4°, a few
  /// degrees at worst); a real bend of that size fails the joined line's residual test.
  double merge_collinear_rad = 12.9 * M_PI / 180.0;
};

/// Splits at the breaks and classifies each segment: straight when either the FVE or the
/// residual test says straight (the thesis's combined rule), otherwise a circular arc when
/// the circle fits within the noise, otherwise curved. Throws StageError("segment") for a
/// path of fewer than 3 points.
std::vector<Segment> segment_and_classify(const Points& path, const SegmentParams& sp,
                                          const ClassifyParams& cp);

/// Path-only reconstruction (thesis eq. 6.10; eq. 6.13 with α = 1), `pipeline.reconstruct`.
struct ReconstructParams {
  double radius_m = 20e-3;  ///< `radius_mm`: the reconstruction neighbourhood N_P
  int degree = 2;           ///< `degree`: polynomial degree in the principal plane
  /// `beta`: the amount of reconstruction. β = 1 is eq. 6.13 exactly; β = 0 leaves the point
  /// where it was; in between the point moves linearly. (Read literally, eq. 6.13 with β < 1
  /// would pull points toward the local principal axis, the opposite of "less reconstruction".)
  double beta = 1.0;
  bool lines = true;    ///< `lines`: straight segments become their fitted line
  bool circles = true;  ///< `circles`: circular arcs become their Taubin circle (§6.5)
};

/// Reconstructs every point of `path` segment by segment. Throws StageError("reconstruct")
/// when the path is shorter than the radius or a neighbourhood has too few points for the
/// polynomial.
Points reconstruct_path(const Points& path, const std::vector<Segment>& segments,
                        const ReconstructParams& params);

/// The polynomial reconstruction of one point from a neighbourhood (eq. 6.10), exposed for
/// the surface-assisted variant: p̃ = μ + Cˣ x̂ + Cʸ f(x̂).
Eigen::Vector3d reconstruct_point(const Points& neighbourhood, const Eigen::Vector3d& p, int degree,
                                  double beta);

}  // namespace tracetwin::core
