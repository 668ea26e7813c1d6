#include "tracetwin/core/params.hpp"

#include <cmath>

namespace tracetwin::core {

namespace {
// Reads a length given in mm into metres, with its range in mm.
double mm(hal::ConfigSection& s, const char* key, double def_m, double min_mm, double max_mm) {
  return 1e-3 * s.number(key, 1e3 * def_m, min_mm, max_mm);
}
}  // namespace

PipelineParams load_pipeline_params(hal::ConfigSection s) {
  PipelineParams p;
  p.resample.spacing_m = mm(s, "resample_mm", p.resample.spacing_m, 0.05, 50.0);

  auto f = s.section("filter");
  p.filter.measurement_sigma_m =
      mm(f, "measurement_sigma_mm", p.filter.measurement_sigma_m, 1e-4, 100.0);
  p.filter.accel_sigma_m_s2 = mm(f, "accel_sigma_mm_s2", p.filter.accel_sigma_m_s2, 1e-3, 1e6);
  p.filter.gate_sigma = f.number("gate_sigma", p.filter.gate_sigma, 1.0, 1e3);
  p.filter.initial_speed_sigma_m_s =
      mm(f, "initial_speed_sigma_mm_s", p.filter.initial_speed_sigma_m_s, 1e-3, 1e5);
  f.finish();

  auto g = s.section("segment");
  const std::string method = g.choice("method", "differentiation", {"differentiation", "pca"});
  p.segment.method =
      method == "pca" ? SegmentParams::Method::Pca : SegmentParams::Method::Differentiation;
  p.segment.baseline_m = mm(g, "baseline_mm", p.segment.baseline_m, 0.1, 500.0);
  p.segment.min_dot = g.number("min_dot", p.segment.min_dot, -1.0, 1.0);
  p.segment.fve_radius_m = mm(g, "fve_radius_mm", p.segment.fve_radius_m, 0.1, 500.0);
  p.segment.fve_threshold = g.number("fve_threshold", p.segment.fve_threshold, 0.5, 1.0);
  p.segment.min_segment_m = mm(g, "min_segment_mm", p.segment.min_segment_m, 0.0, 1e4);
  p.segment.refine_window_m = mm(g, "refine_window_mm", p.segment.refine_window_m, 1.0, 1e4);
  g.finish();

  auto c = s.section("classify");
  p.classify.fve2_max = c.number("fve2_max", p.classify.fve2_max, 0.0, 0.5);
  p.classify.line_circle_ratio =
      c.number("line_circle_ratio", p.classify.line_circle_ratio, 1.0, 100.0);
  p.classify.line_fit_max_m = mm(c, "line_fit_max_mm", p.classify.line_fit_max_m, 0.0, 100.0);
  p.classify.circle_rms_max_m = mm(c, "circle_rms_max_mm", p.classify.circle_rms_max_m, 0.0, 100.0);
  p.classify.circle_rms_ratio = c.number("circle_rms_ratio", p.classify.circle_rms_ratio, 0.0, 1.0);
  p.classify.merge_collinear_rad =
      M_PI / 180.0 *
      c.number("merge_collinear_deg", 180.0 / M_PI * p.classify.merge_collinear_rad, 0.0, 45.0);
  c.finish();

  auto r = s.section("reconstruct");
  p.reconstruct.radius_m = mm(r, "radius_mm", p.reconstruct.radius_m, 0.5, 1e4);
  p.reconstruct.degree = static_cast<int>(r.integer("degree", p.reconstruct.degree, 1, 6));
  p.reconstruct.beta = r.number("beta", p.reconstruct.beta, 0.0, 1.0);
  p.reconstruct.lines = r.boolean("lines", p.reconstruct.lines);
  p.reconstruct.circles = r.boolean("circles", p.reconstruct.circles);
  r.finish();

  auto g2 = s.section("program");
  p.program.speed_m_s = mm(g2, "speed_mm_s", p.program.speed_m_s, 0.1, 2000.0);
  p.program.approach_m = mm(g2, "approach_mm", p.program.approach_m, 0.0, 500.0);
  p.program.joint_speed_fraction =
      g2.number("joint_speed_fraction", p.program.joint_speed_fraction, 0.001, 1.0);
  p.program.joint_speed_margin =
      g2.number("joint_speed_margin", p.program.joint_speed_margin, 0.05, 1.0);
  g2.finish();

  auto cl = s.section("cloud");
  p.cloud.crop_radius_m = mm(cl, "crop_radius_mm", p.cloud.crop_radius_m, 1.0, 1000.0);
  p.cloud.outlier_radius_m = mm(cl, "outlier_radius_mm", p.cloud.outlier_radius_m, 0.1, 100.0);
  p.cloud.outlier_min_neighbours = static_cast<int>(
      cl.integer("outlier_min_neighbours", p.cloud.outlier_min_neighbours, 0, 1000));
  p.cloud.sor_neighbours =
      static_cast<int>(cl.integer("sor_neighbours", p.cloud.sor_neighbours, 2, 1000));
  p.cloud.sor_stddev = cl.number("sor_stddev", p.cloud.sor_stddev, 0.1, 100.0);
  p.cloud.sor_local = cl.boolean("sor_local", p.cloud.sor_local);
  p.cloud.voxel_m = mm(cl, "voxel_mm", p.cloud.voxel_m, 0.0, 50.0);
  p.cloud.mls_radius_m = mm(cl, "mls_radius_mm", p.cloud.mls_radius_m, 0.5, 200.0);
  p.cloud.mls_order = static_cast<int>(cl.integer("mls_order", p.cloud.mls_order, 0, 4));
  p.cloud.curvature_radius_m =
      mm(cl, "curvature_radius_mm", p.cloud.curvature_radius_m, 0.5, 200.0);
  p.cloud.edge_fraction = cl.number("edge_fraction", p.cloud.edge_fraction, 0.001, 1.0);
  p.cloud.corner_radius_m = mm(cl, "corner_radius_mm", p.cloud.corner_radius_m, 0.5, 200.0);
  p.cloud.corner_exclude_m = mm(cl, "corner_exclude_mm", p.cloud.corner_exclude_m, 0.0, 200.0);
  p.cloud.corner_sagitta_m = mm(cl, "corner_sagitta_mm", p.cloud.corner_sagitta_m, 0.0, 200.0);
  p.cloud.corner_keep_unfitted = cl.boolean("corner_keep_unfitted", p.cloud.corner_keep_unfitted);
  cl.finish();

  auto rg = s.section("registration");
  p.registration.max_iterations =
      static_cast<int>(rg.integer("max_iterations", p.registration.max_iterations, 1, 10000));
  p.registration.initial_angle_rad =
      M_PI / 180.0 *
      rg.number("initial_angle_deg", 180.0 / M_PI * p.registration.initial_angle_rad, 0.0, 90.0);
  p.registration.max_pair_distance_m =
      mm(rg, "max_pair_distance_mm", p.registration.max_pair_distance_m, 0.1, 1000.0);
  const std::string reg_method = rg.choice(
      "method",
      p.registration.none ? "none" : (p.registration.direction_space ? "direction" : "location"),
      {"location", "direction", "none"});
  p.registration.direction_space = reg_method == "direction";
  p.registration.none = reg_method == "none";
  p.registration.direction_window_m =
      mm(rg, "direction_window_mm", p.registration.direction_window_m, 0.1, 1000.0);
  p.registration.accept_rms_m = mm(rg, "accept_rms_mm", p.registration.accept_rms_m, 0.01, 1000.0);
  p.registration.max_move_m = mm(rg, "max_move_mm", p.registration.max_move_m, 0.1, 10000.0);
  p.registration.suspect_move_m =
      mm(rg, "suspect_move_mm", p.registration.suspect_move_m, 0.01, 10000.0);
  p.registration.direction_polish = rg.boolean("direction_polish", p.registration.direction_polish);
  p.registration.rotation_gain = rg.number("rotation_gain", p.registration.rotation_gain, 0.0, 1.0);
  p.registration.max_turn_rad =
      M_PI / 180.0 *
      rg.number("max_turn_deg", 180.0 / M_PI * p.registration.max_turn_rad, 0.0, 180.0);
  rg.finish();

  auto fr = s.section("frames");
  p.frames.normal_radius_m = mm(fr, "normal_radius_mm", p.frames.normal_radius_m, 0.5, 1000.0);
  p.frames.smoothing_m = mm(fr, "smoothing_mm", p.frames.smoothing_m, 0.0, 1000.0);
  p.frames.normal_slab_m = mm(fr, "normal_slab_mm", p.frames.normal_slab_m, 0.0, 1000.0);
  p.frames.direction_window_m =
      mm(fr, "direction_window_mm", p.frames.direction_window_m, 0.0, 1000.0);
  p.frames.symmetric_tool = fr.boolean("symmetric_tool", p.frames.symmetric_tool);
  fr.finish();

  auto sc = s.section("scan");
  p.scan.standoff_m = mm(sc, "standoff_mm", p.scan.standoff_m, 100.0, 5000.0);
  p.scan.max_span_m = mm(sc, "max_span_mm", p.scan.max_span_m, 10.0, 5000.0);
  p.scan.side_tilt_rad =
      M_PI / 180.0 * sc.number("side_tilt_deg", 180.0 / M_PI * p.scan.side_tilt_rad, 0.0, 60.0);
  p.scan.max_turn_rad =
      M_PI / 180.0 * sc.number("max_turn_deg", 180.0 / M_PI * p.scan.max_turn_rad, 10.0, 180.0);
  p.scan.max_plane_tilt_rad =
      M_PI / 180.0 *
      sc.number("max_plane_tilt_deg", 180.0 / M_PI * p.scan.max_plane_tilt_rad, 0.0, 90.0);
  p.scan.view_search = sc.boolean("view_search", p.scan.view_search);
  p.scan.max_face_incidence_rad =
      M_PI / 180.0 *
      sc.number("max_face_incidence_deg", 180.0 / M_PI * p.scan.max_face_incidence_rad, 1.0, 89.0);
  p.scan.min_standoff_m = mm(sc, "min_standoff_mm", p.scan.min_standoff_m, 100.0, 5000.0);
  p.scan.max_standoff_m = mm(sc, "max_standoff_mm", p.scan.max_standoff_m, 100.0, 5000.0);
  if (p.scan.min_standoff_m > p.scan.max_standoff_m)
    sc.error("min_standoff_mm", "must not exceed max_standoff_mm");
  p.scan.joint_speed_fraction =
      sc.number("joint_speed_fraction", p.scan.joint_speed_fraction, 0.001, 1.0);
  p.scan.settle_s = sc.number("settle_s", p.scan.settle_s, 0.0, 60.0);
  p.scan.measure_s = sc.number("measure_s", p.scan.measure_s, 0.001, 60.0);
  p.scan.merge_gain = sc.number("merge_gain", p.scan.merge_gain, 0.0, 1.0);
  p.scan.merge_max_move_m = mm(sc, "merge_max_move_mm", p.scan.merge_max_move_m, 0.0, 1000.0);
  p.scan.frames_per_scan =
      static_cast<int>(sc.integer("frames_per_scan", p.scan.frames_per_scan, 1, 100));
  p.scan.merge_icp = sc.boolean("merge_icp", p.scan.merge_icp);
  p.scan.merge_max_pair_m = mm(sc, "merge_max_pair_mm", p.scan.merge_max_pair_m, 0.1, 1000.0);
  sc.finish();

  auto en = s.section("ends");
  p.ends.trim = en.boolean("trim", p.ends.trim);
  p.ends.stretch_m = mm(en, "stretch_mm", p.ends.stretch_m, 1.0, 1000.0);
  p.ends.band_m = mm(en, "band_mm", p.ends.band_m, 0.1, 100.0);
  p.ends.min_points = static_cast<int>(en.integer("min_points", p.ends.min_points, 3, 100000));
  p.ends.allowance_m = mm(en, "allowance_mm", p.ends.allowance_m, 0.0, 100.0);
  p.ends.off_edge_m = mm(en, "off_edge_mm", p.ends.off_edge_m, 0.0, 100.0);
  en.finish();

  auto fu = s.section("fusion");
  p.fusion.radius_m = mm(fu, "radius_mm", p.fusion.radius_m, 0.5, 1e4);
  p.fusion.degree = static_cast<int>(fu.integer("degree", p.fusion.degree, 1, 6));
  p.fusion.alpha = fu.number("alpha", p.fusion.alpha, 0.0, 1.0);
  p.fusion.beta = fu.number("beta", p.fusion.beta, 0.0, 1.0);
  p.fusion.surface_k = static_cast<int>(fu.integer("surface_k", p.fusion.surface_k, 3, 10000));
  p.fusion.face_noise_sigmas =
      fu.number("face_noise_sigmas", p.fusion.face_noise_sigmas, 0.0, 1e3);
  p.fusion.segment_fit = fu.boolean("segment_fit", p.fusion.segment_fit);
  p.fusion.segment_band_m = mm(fu, "segment_band_mm", p.fusion.segment_band_m, 0.1, 100.0);
  p.fusion.confirm_band_m = mm(fu, "confirm_band_mm", p.fusion.confirm_band_m, 0.1, 100.0);
  p.fusion.confirm_rms_m = mm(fu, "confirm_rms_mm", p.fusion.confirm_rms_m, 0.01, 100.0);
  p.fusion.edge_3d = fu.boolean("edge_3d", p.fusion.edge_3d);
  fu.finish();

  s.finish();
  return p;
}

}  // namespace tracetwin::core
