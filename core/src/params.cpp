#include "tracetwin/core/params.hpp"

#include "param_visitors.hpp"

#include <cmath>
#include <vector>

namespace tracetwin::core {

namespace {
using detail::kDeg;

// One section of `pipeline:` each, in the file's order (visit, below, walks them all).
template <class V>
void visit_filter(PipelineParams& p, V& v) {
  v.section("filter");
  v.length("measurement_sigma_mm", p.filter.measurement_sigma_m, 1e-4, 100.0, "mm",
           "the tracker's noise per position sample (Kalman measurement sigma)");
  v.length("accel_sigma_mm_s2", p.filter.accel_sigma_m_s2, 1e-3, 1e6, "mm/s^2",
           "the hand's acceleration (Kalman process sigma)");
  v.number("gate_sigma", p.filter.gate_sigma, 1.0, 1e3, "",
           "a sample whose innovation lies beyond this Mahalanobis distance is an outlier");
  v.length("initial_speed_sigma_mm_s", p.filter.initial_speed_sigma_m_s, 1e-3, 1e5, "mm/s",
           "prior spread of the pen's first velocity");
  v.end();
}

template <class V>
void visit_segment(PipelineParams& p, V& v) {
  v.section("segment");
  std::string method = p.segment.method == SegmentParams::Method::Pca ? "pca" : "differentiation";
  v.choice("method", method, {"differentiation", "pca"},
           "how breaks are found: chord directions (differentiation) or local PCA (eq. 6.3)");
  p.segment.method =
      method == "pca" ? SegmentParams::Method::Pca : SegmentParams::Method::Differentiation;
  v.length("baseline_mm", p.segment.baseline_m, 0.1, 500.0, "mm",
           "differentiation: the chord ahead and behind each point");
  v.number("min_dot", p.segment.min_dot, -1.0, 1.0, "",
           "differentiation: a break where the chords' dot product falls below this");
  v.length("fve_radius_mm", p.segment.fve_radius_m, 0.1, 500.0, "mm",
           "PCA: the neighbourhood of the fraction of variance explained");
  v.number("fve_threshold", p.segment.fve_threshold, 0.5, 1.0, "",
           "PCA: breaks at the FVE's minima below this");
  v.length("min_segment_mm", p.segment.min_segment_m, 0.0, 1e4, "mm",
           "no segment shorter than this");
  v.length("refine_window_mm", p.segment.refine_window_m, 1.0, 1e4, "mm",
           "lines fitted this far on each side of a break place it at the corner");
  v.end();
}

template <class V>
void visit_classify(PipelineParams& p, V& v) {
  v.section("classify");
  v.number("fve2_max", p.classify.fve2_max, 0.0, 0.5, "",
           "a segment whose second PCA share lambda2/(lambda1+lambda2) is below this is straight");
  v.number("line_circle_ratio", p.classify.line_circle_ratio, 1.0, 100.0, "",
           "straight when the line's RMS is below this times the circle's (and line_fit_max)");
  v.length("line_fit_max_mm", p.classify.line_fit_max_m, 0.0, 100.0, "mm",
           "the line's RMS must be below this (the hand's error level) for the residual test");
  v.length("circle_rms_max_mm", p.classify.circle_rms_max_m, 0.0, 100.0, "mm",
           "a circular arc's fit RMS must be below this");
  v.number("circle_rms_ratio", p.classify.circle_rms_ratio, 0.0, 1.0, "",
           "... and below this share of its radius");
  v.angle("merge_collinear_deg", p.classify.merge_collinear_rad, 0.0, 45.0,
          "neighbouring straight segments within this angle that fit one line are one (0: off)");
  v.end();
}

template <class V>
void visit_reconstruct(PipelineParams& p, V& v) {
  v.section("reconstruct");
  v.length("radius_mm", p.reconstruct.radius_m, 0.5, 1e4, "mm",
           "path-only reconstruction: the neighbourhood of each point's polynomial (eq. 6.10)");
  v.integer("degree", p.reconstruct.degree, 1, 6, "the polynomial's degree");
  v.number("beta", p.reconstruct.beta, 0.0, 1.0, "",
           "the amount of reconstruction: 0 leaves the point, 1 moves it onto the fit");
  v.boolean("lines", p.reconstruct.lines, "straight segments become their fitted line");
  v.boolean("circles", p.reconstruct.circles, "circular arcs become their fitted circle");
  v.end();
}

template <class V>
void visit_program(PipelineParams& p, V& v) {
  v.section("program");
  v.length("speed_mm_s", p.program.speed_m_s, 0.1, 2000.0, "mm/s",
           "the TCP's speed along the linear moves");
  v.length("approach_mm", p.program.approach_m, 0.0, 500.0, "mm",
           "approach and retreat along the tool's -z (0: none)");
  v.number("joint_speed_fraction", p.program.joint_speed_fraction, 0.001, 1.0, "",
           "the joint move to the approach point, as a share of top speed");
  v.number("joint_speed_margin", p.program.joint_speed_margin, 0.05, 1.0, "",
           "a linear move whose joints would need more than this share of top speed is slowed");
  v.end();
}

template <class V>
void visit_cloud(PipelineParams& p, V& v) {
  v.section("cloud");
  v.length("crop_radius_mm", p.cloud.crop_radius_m, 1.0, 1000.0, "mm",
           "scan points farther than this from the path are dropped");
  v.length("outlier_radius_mm", p.cloud.outlier_radius_m, 0.1, 100.0, "mm",
           "radius outlier removal: the neighbourhood ...");
  v.integer("outlier_min_neighbours", p.cloud.outlier_min_neighbours, 0, 1000,
            "... and how many points it must hold");
  v.integer("sor_neighbours", p.cloud.sor_neighbours, 2, 1000,
            "statistical outlier removal: k nearest neighbours");
  v.number("sor_stddev", p.cloud.sor_stddev, 0.1, 100.0, "",
           "statistical outlier removal: the bound in robust standard deviations");
  v.boolean("sor_local", p.cloud.sor_local,
            "judge each point's neighbour distance against its neighbours' (a slanted face is "
            "sampled sparser and stays) rather than against the whole cloud's");
  v.length_or_auto("voxel_mm", p.cloud.voxel_m, 0.0, 50.0,
                   "points in each cube of this edge become their centroid (0: off; auto: the "
                   "scanner's pixel footprint at the stand-off)");
  v.integer("max_points", p.cloud.max_points, 0, 100000000,
            "the cropped cloud keeps at most this many points: beyond, the voxel grows (0: no "
            "bound)");
  v.length("mls_radius_mm", p.cloud.mls_radius_m, 0.5, 200.0, "mm",
           "moving least squares smoothing radius");
  v.integer("mls_order", p.cloud.mls_order, 0, 4, "moving least squares polynomial order");
  v.length("curvature_radius_mm", p.cloud.curvature_radius_m, 0.5, 200.0, "mm",
           "the PCA neighbourhood of each point's curvature");
  v.number("edge_fraction", p.cloud.edge_fraction, 0.001, 1.0, "",
           "the most curved share of the points is taken as edge");
  v.length("corner_radius_mm", p.cloud.corner_radius_m, 0.5, 200.0, "mm",
           "the faces' planes beside an edge point are fitted within this radius");
  v.length("corner_exclude_mm", p.cloud.corner_exclude_m, 0.0, 200.0, "mm",
           "the planes are refitted without the points this close to the edge, which MLS "
           "rounds (0: off)");
  v.length("corner_sagitta_mm", p.cloud.corner_sagitta_m, 0.0, 200.0, "mm",
           "a face curved along the edge is fitted only where a plane stays this close to it");
  v.boolean("corner_keep_unfitted", p.cloud.corner_keep_unfitted,
            "keep an edge point with only one face seen around it");
  v.boolean("boundary", p.boundary.enabled,
            "where no corner point lies near the path, the edge is where the scanned face "
            "beside it ends");
  v.length("boundary_gap_mm", p.boundary.gap_m, 0.5, 200.0, "mm",
           "a path point with no corner point this close gets its edge from the face's end");
  v.length("boundary_radius_mm", p.boundary.radius_m, 1.0, 200.0, "mm",
           "the face's end is looked for within this of the path point");
  v.number("boundary_inset_samples", p.boundary.inset_samples, 0.0, 20.0, "",
           "a scanned face ends this many point spacings inside its true border");
  v.end();
}

template <class V>
void visit_registration(PipelineParams& p, V& v) {
  v.section("registration");
  v.integer("max_iterations", p.registration.max_iterations, 1, 10000, "ICP iterations at most");
  v.angle("initial_angle_deg", p.registration.initial_angle_rad, 0.0, 90.0,
          "the extra ICP starts turn the path by +- this about its axes");
  v.length("max_pair_distance_mm", p.registration.max_pair_distance_m, 0.1, 1000.0, "mm",
           "path-to-edge pairs farther apart are ignored");
  std::string reg = p.registration.none              ? "none"
                    : p.registration.direction_space ? "direction"
                                                     : "location";
  v.choice("method", reg, {"location", "direction", "none"},
           "path-to-edge registration in location space, direction space (thesis 6.4) or none");
  p.registration.direction_space = reg == "direction";
  p.registration.none = reg == "none";
  v.length("direction_window_mm", p.registration.direction_window_m, 0.1, 1000.0, "mm",
           "direction space: the path's tangent over +- this arc length");
  v.length("accept_rms_mm", p.registration.accept_rms_m, 0.01, 1000.0, "mm",
           "a registration ending with a larger RMS is not applied");
  v.length("max_move_mm", p.registration.max_move_m, 0.1, 10000.0, "mm",
           "a registration moving a path point farther is refused (a wrong match)");
  v.length("suspect_move_mm", p.registration.suspect_move_m, 0.01, 10000.0, "mm",
           "an accepted registration moving a point farther warns that a calibration is off");
  v.boolean("direction_polish", p.registration.direction_polish,
            "direction space: a location-space ICP from its result");
  v.number("rotation_gain", p.registration.rotation_gain, 0.0, 1.0, "",
           "the rigid ICP is kept only when its RMS is below this times the translation-only "
           "one (0: never turn)");
  v.angle("max_turn_deg", p.registration.max_turn_rad, 0.0, 180.0,
          "... and only when it turns the path by at most this");
  v.end();
}

template <class V>
void visit_frames(PipelineParams& p, V& v) {
  v.section("frames");
  v.length("normal_radius_mm", p.frames.normal_radius_m, 0.5, 1000.0, "mm",
           "surface normals at the path from the cloud within this radius");
  v.length("smoothing_mm", p.frames.smoothing_m, 0.0, 1000.0, "mm",
           "normals averaged over +- this arc length");
  v.length("normal_slab_mm", p.frames.normal_slab_m, 0.0, 1000.0, "mm",
           "only face points within +- this along the path count (0: the whole sphere)");
  v.length("direction_window_mm", p.frames.direction_window_m, 0.0, 1000.0, "mm",
           "the path direction as the chord over +- this arc length");
  v.boolean("symmetric_tool", p.frames.symmetric_tool,
            "the tool is round about its axis: x stays along the path's main direction");
  v.end();
}

template <class V>
void visit_scan(PipelineParams& p, V& v) {
  v.section("scan");
  v.length("standoff_mm", p.scan.standoff_m, 100.0, 5000.0, "mm",
           "scanner to path distance (Kinect v1: about 0.5-0.55 m, thesis 5.2)");
  v.length("max_span_mm", p.scan.max_span_m, 10.0, 5000.0, "mm",
           "the longest stretch of path one scan covers");
  v.angle("side_tilt_deg", p.scan.side_tilt_rad, 0.0, 60.0,
          "each stretch is scanned from both sides, tilted this much about its direction");
  v.angle("max_turn_deg", p.scan.max_turn_rad, 10.0, 180.0,
          "a stretch turning more than this is cut in two");
  v.angle("max_plane_tilt_deg", p.scan.max_plane_tilt_rad, 0.0, 90.0,
          "a curved path whose plane tilts more from up than this is viewed as a straight one");
  v.boolean("view_search", p.scan.view_search,
            "an unreachable view is looked for nearby (turn, swing, tilt, stand-off, wrist) "
            "before it is tilted back");
  v.angle("max_face_incidence_deg", p.scan.max_face_incidence_rad, 1.0, 89.0,
          "a searched view must see the faces beside the path within this angle of their normal");
  v.length("min_standoff_mm", p.scan.min_standoff_m, 100.0, 5000.0, "mm",
           "the nearest stand-off the view search may use");
  v.length("max_standoff_mm", p.scan.max_standoff_m, 100.0, 5000.0, "mm",
           "the farthest stand-off the view search may use");
  v.require(p.scan.min_standoff_m <= p.scan.max_standoff_m, "min_standoff_mm",
            "must not exceed max_standoff_mm");
  v.number("joint_speed_fraction", p.scan.joint_speed_fraction, 0.001, 1.0, "",
           "the joint move to a scan pose, as a share of top speed");
  v.number("settle_s", p.scan.settle_s, 0.0, 60.0, "s", "wait after the motion before measuring");
  v.number("measure_s", p.scan.measure_s, 0.001, 60.0, "s",
           "the tracked scanner pose is averaged over this long");
  v.number("merge_gain", p.scan.merge_gain, 0.0, 1.0, "",
           "merge ICP: applied only when its RMS is below this share of the tracked one");
  v.length("merge_max_move_mm", p.scan.merge_max_move_m, 0.0, 1000.0, "mm",
           "merge ICP: nor when it moves the scan's points farther (RMS) than this");
  v.integer("frames_per_scan", p.scan.frames_per_scan, 1, 100,
            "depth frames averaged per pixel at each scan pose");
  v.integer(
      "sub_poses", p.scan.sub_poses, 1, 9,
      "each scan pose taken from this many poses shifted along the flange's x, frames shared");
  v.length("sub_pose_spread_mm", p.scan.sub_pose_spread_m, 0.0, 100.0, "mm",
           "the sub-poses lie within +- this of the scan pose");
  v.integer("max_added_views", p.scan.max_added_views, 0, 32,
            "side views added on stretches of the path the first scans left with no corner point");
  v.number("max_marker_error_ratio", p.scan.max_marker_error_ratio, 0.0, 100.0, "",
           "a view whose scanner body's marker error is over this times the views' median is "
           "left out (0: off)");
  v.boolean("merge_icp", p.scan.merge_icp, "later scans ICP-aligned to the first (thesis 5.3)");
  v.length("merge_max_pair_mm", p.scan.merge_max_pair_m, 0.1, 1000.0, "mm",
           "merge ICP: pairs farther apart are ignored");
  v.end();
}

template <class V>
void visit_ends(PipelineParams& p, V& v) {
  v.section("ends");
  v.boolean("trim", p.ends.trim, "the path's ends past the scanned edge's ends are cut");
  v.length("stretch_mm", p.ends.stretch_m, 1.0, 1000.0, "mm",
           "the edge near an end: corner points near the path's last stretch of this length");
  v.length("band_mm", p.ends.band_m, 0.1, 100.0, "mm", "... within this distance of it");
  v.integer("min_points", p.ends.min_points, 3, 100000,
            "an end with fewer corner points near it is kept");
  v.length("allowance_mm", p.ends.allowance_m, 0.0, 100.0, "mm",
           "how far short of an edge's real end its corner points may stop (MLS rounds it)");
  v.length("off_edge_mm", p.ends.off_edge_m, 0.0, 100.0, "mm",
           "a point past the last corner point farther than this from the edge's line is off it");
  v.boolean("hand_ends", p.ends.hand_ends,
            "the registered path's ends put back where the hand's were along it");
  v.boolean("end_face", p.ends.end_face,
            "the path stops at the part's end face where the scan shows one");
  v.length("end_face_radius_mm", p.ends.end_face_radius_m, 1.0, 100.0, "mm",
           "the end face's points: within this of the edge's line and of its end");
  v.angle("end_face_max_angle_deg", p.ends.end_face_max_angle_rad, 1.0, 89.0,
          "... with their normals within this angle of the edge's direction");
  v.end();
}

template <class V>
void visit_fusion(PipelineParams& p, V& v) {
  v.section("fusion");
  v.length("radius_mm", p.fusion.radius_m, 0.5, 1e4, "mm",
           "surface fusion: the neighbourhood of path and scan points (r)");
  v.integer("degree", p.fusion.degree, 1, 6, "the local polynomials' degree");
  v.number("alpha", p.fusion.alpha, 0.0, 1.0, "",
           "the path's weight against the scan's (1: path only, 0: scan only; paper 5, Fig. 8)");
  v.length("hand_error_mm", p.fusion.hand_error_m, 0.0, 100.0, "mm",
           "alpha holds where the path is this close to its scanned target; farther, it falls "
           "with the square of the ratio (0: alpha everywhere)");
  v.number("beta", p.fusion.beta, 0.0, 1.0, "", "the amount of reconstruction");
  v.integer("surface_k", p.fusion.surface_k, 3, 10000,
            "nearest surface points used where no edge is near");
  v.number("face_noise_sigmas", p.fusion.face_noise_sigmas, 0.0, 1e3, "",
           "over a face, height above it beyond this many robust sigmas is a lifted pen, "
           "taken back onto the face");
  v.boolean("segment_fit", p.fusion.segment_fit,
            "a straight or circular segment takes one line or circle through its edge points");
  v.length("segment_band_mm", p.fusion.segment_band_m, 0.1, 100.0, "mm",
           "edge points this close to a segment are its");
  v.length("confirm_band_mm", p.fusion.confirm_band_m, 0.1, 100.0, "mm",
           "the scan's check of a line or arc: edge points within this of the segment ...");
  v.length("confirm_rms_mm", p.fusion.confirm_rms_m, 0.01, 100.0, "mm",
           "... must fit its line or circle within this RMS, else it is curved");
  v.boolean("edge_3d", p.fusion.edge_3d,
            "near an edge the path moves toward it in both directions across the path");
  v.end();
}

// Every pipeline parameter once: its key, its range in the file's units and what it means.
// Reading a scenario (Loader) and listing the parameters (Lister: `tracetwin params`, the
// report's parameters) both walk this one list, so the two cannot drift apart.
template <class V>
void visit(PipelineParams& p, V& v) {
  v.length("resample_mm", p.resample.spacing_m, 0.05, 50.0, "mm",
           "spacing of the filtered path's points in space (thesis Fig. 6.2: 1.5 mm)");
  visit_filter(p, v);
  visit_segment(p, v);
  visit_classify(p, v);
  visit_reconstruct(p, v);
  visit_program(p, v);
  visit_cloud(p, v);
  visit_registration(p, v);
  visit_frames(p, v);
  visit_scan(p, v);
  visit_ends(p, v);
  visit_fusion(p, v);
}

}  // namespace

PipelineParams load_pipeline_params(hal::ConfigSection s) {
  PipelineParams p;
  detail::load(p, std::move(s), [](auto& values, auto& v) { visit(values, v); });
  return p;
}

std::vector<ParamEntry> pipeline_param_entries(const PipelineParams& params) {
  return detail::listed(params, [](auto& values, auto& v) { visit(values, v); });
}

}  // namespace tracetwin::core
