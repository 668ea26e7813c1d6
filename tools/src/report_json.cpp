#include "report_json.hpp"

#include <algorithm>
#include <cmath>

#include "parameters.hpp"

namespace tracetwin::tools {

namespace {
using json = nlohmann::ordered_json;
constexpr double kDeg = 180.0 / M_PI;

json null_or(bool present, const json& v) { return present ? v : json(nullptr); }
json text_or_null(const std::string& s) { return s.empty() ? json(nullptr) : json(s); }
json mm3(const Eigen::Vector3d& v_m) {
  return json::array({figure(v_m.x() * 1e3), figure(v_m.y() * 1e3), figure(v_m.z() * 1e3)});
}
json series(const std::vector<double>& v) {
  json a = json::array();
  for (double d : v) a.push_back(figure(d));
  return a;
}

json stats(const ErrorStats& e) {
  if (!e.present) return nullptr;
  json o{{"max_mm", figure(e.max_mm)},
         {"mean_mm", figure(e.mean_mm)},
         {"rms_mm", figure(e.rms_mm)},
         {"points", e.points}};
  if (e.normal_present) {
    o["normal_max_mm"] = figure(e.normal_max_mm);
    o["normal_mean_mm"] = figure(e.normal_mean_mm);
  }
  return o;
}
// An intermediate stage's figures with its mean signed offset from the truth (a bias).
json stage_stats(const ErrorStats& e) {
  json s = stats(e);
  if (e.present && e.offset_present) {
    s["offset_normal_mm"] = figure(e.offset_normal_mm);
    s["offset_binormal_mm"] = figure(e.offset_binormal_mm);
  }
  return s;
}

// metrics.calibration.scanner: where the mount came from, the hand-eye fit's figures when the
// run made it, and on the twin its error against the real mount.
json scanner_calibration(const core::PipelineResult& r, const Evaluation& ev) {
  json o{{"source", r.scanner_calibration ? "hand-eye in the run" : "file"}};
  if (r.scanner_calibration) {
    const core::HandEyeCalibration& c = *r.scanner_calibration;
    const double fx = r.camera_intrinsics.fx;
    o["body_scanner_mm"] = mm3(c.T_body_scanner.translation());
    o["initial_rms_mm"] = figure(c.initial_rms_m * 1e3);
    o["rms_mm"] = figure(c.rms_m * 1e3);
    o["matches"] = c.matches;
    o["iterations"] = c.iterations;
    o["sigma_mm"] = mm3(c.sigma.head<3>());
    o["sigma_deg"] = {figure(c.sigma[3] * kDeg), figure(c.sigma[4] * kDeg),
                      figure(c.sigma[5] * kDeg)};
    o["focal_scale_pct"] = figure(c.depth.focal_scale * 100.0);
    o["sigma_focal_pct"] = figure(c.sigma_focal * 100.0);
    o["principal_px"] = {figure(c.depth.principal.x() * fx), figure(c.depth.principal.y() * fx)};
    o["sigma_principal_px"] = {figure(c.sigma_principal.x() * fx),
                               figure(c.sigma_principal.y() * fx)};
    o["radial_per_m"] = figure(c.depth.radial_per_m);
    o["sigma_radial_per_m"] = figure(c.sigma_radial_per_m);
  }
  if (const auto& m = ev.scanner_mount_error) {
    o["error_mm"] = figure(m->mm);
    o["error_deg"] = figure(m->deg);
    o["error_at_standoff_mm"] = figure(m->at_standoff_mm);
    o["error_xyz_mm"] = mm3(1e-3 * m->xyz_mm);
    o["points_error_rms_mm"] = figure(m->points_rms_mm);
    o["points_error_max_mm"] = figure(m->points_max_mm);
    o["true_focal_scale_pct"] = figure(m->true_focal_scale_pct);
  }
  return o;
}

json scan_views(const core::PipelineResult& r, const Evaluation& ev) {
  json a = json::array();
  for (std::size_t i = 0; i < r.scan_views.size(); ++i) {
    const core::ScanView& v = r.scan_views[i];
    json o{{"planned_tilt_deg", figure(v.planned_tilt_rad * kDeg)},
           {"tilt_deg", figure(v.tilt_rad * kDeg)},
           {"spin_deg", figure(v.spin_rad * kDeg)},
           {"swing_deg", figure(v.swing_rad * kDeg)},
           {"standoff_mm", figure(v.standoff_m * 1e3)},
           {"side_view", figure(v.side_view)},
           {"joint_margin_deg", figure(v.joint_margin_rad * kDeg)},
           {"candidates", v.candidates},
           {"added", v.added}};
    if (i < r.scans.size()) {
      o["body_marker_error_mm"] = figure(r.scans[i].body_marker_error_m * 1e3);
      o["body_markers"] = r.scans[i].body_markers;
      o["left_out"] = text_or_null(r.scans[i].left_out);
    }
    if (i < ev.scan_poses.size()) {
      const Evaluation::ScanPose& e = ev.scan_poses[i];
      o["pose_error"] = {{"position_mm", figure(e.position_mm)},
                         {"angle_deg", figure(e.angle_deg)},
                         {"at_standoff_mm", figure(e.at_standoff_mm)}};
    }
    a.push_back(o);
  }
  return a;
}

// The demonstration's segments (thesis §6.3) along the resampled path, with the figures that
// classified them and the class the scanned edge left them.
json segments(const core::PipelineResult& r) {
  json a = json::array();
  std::vector<double> s(r.resampled.size(), 0.0);
  for (std::size_t i = 1; i < s.size(); ++i)
    s[i] = s[i - 1] + (r.resampled[i] - r.resampled[i - 1]).norm();
  for (std::size_t k = 0; k < r.segments.size(); ++k) {
    const core::Segment& g = r.segments[k];
    const bool in = g.last < s.size();
    json o{{"kind", core::to_string(g.kind)},
           {"first", g.first},
           {"last", g.last},
           {"from_mm", null_or(in, figure(in ? s[g.first] * 1e3 : 0.0))},
           {"to_mm", null_or(in, figure(in ? s[g.last] * 1e3 : 0.0))},
           {"fve2", figure(g.fve2)},
           {"line_rms_mm", figure(g.line_rms_m * 1e3)},
           {"circle_rms_mm", null_or(std::isfinite(g.circle_rms_m), figure(g.circle_rms_m * 1e3))},
           {"radius_mm", null_or(std::isfinite(g.circle_rms_m), figure(g.circle.radius_m * 1e3))}};
    const bool checked = k < r.segments_confirmed.size();
    const core::Segment* c = checked ? &r.segments_confirmed[k] : nullptr;
    o["after_scan"] = checked ? json(core::to_string(c->kind)) : json(nullptr);
    o["scan_points"] = checked ? json(c->scan_points) : json(nullptr);
    o["scan_rms_mm"] = c && c->scan_rms_m >= 0.0 ? figure(c->scan_rms_m * 1e3) : json(nullptr);
    o["scan_offset_mm"] =
        c && c->scan_offset_m >= 0.0 ? figure(c->scan_offset_m * 1e3) : json(nullptr);
    a.push_back(o);
  }
  return a;
}

json registration(const core::PipelineResult& r) {
  return {{"rms_mm", figure(r.registration.rms_m * 1e3)},
          {"starts", r.registration.starts},
          {"best_start", r.registration.best_start},
          {"translation_rms_mm", figure(r.registration.translation_rms_m * 1e3)},
          {"turned", r.registration.turned},
          {"shift_mm", figure(r.registration.T.translation().norm() * 1e3)},
          {"turn_deg", figure(Eigen::AngleAxisd(r.registration.T.linear()).angle() * kDeg)},
          {"accepted", r.registration_accepted},
          {"move_max_mm", figure(r.registration_move_m * 1e3)},
          {"method", r.registration_method},
          {"trimmed_start", r.trimmed_start},
          {"trimmed_end", r.trimmed_end},
          {"segments_demoted", r.segments_demoted},
          {"share_over_face", figure(r.share_over_face)},
          {"edge_points", r.edges.size()},
          {"boundary_points", r.boundary_points},
          {"cloud_points", r.cloud.points.size()},
          {"cloud_voxel_mm", figure(r.cloud_voxel_m * 1e3)},
          {"scans", r.scans.size()},
          {"segments_fitted", r.segments_fitted},
          {"edge_coverage", figure(r.edge_coverage.share)},
          {"unconfirmed_from_mm", figure(r.edge_coverage.gap_from_m * 1e3)},
          {"unconfirmed_to_mm", figure(r.edge_coverage.gap_to_m * 1e3)}};
}

json calibration(const core::PipelineResult& r, const Evaluation& ev) {
  double correction_max = 0.0;
  for (const auto& c : r.corrections)
    correction_max = std::max(correction_max, c.translation().norm() * 1e3);
  const auto& windows = r.correction_windows;
  return {
      {"robot_rms_mm", figure(r.robot_calibration.rms_position_m * 1e3)},
      {"robot_max_mm", figure(r.robot_calibration.max_position_m * 1e3)},
      {"robot_rms_deg", figure(r.robot_calibration.rms_rotation_rad * kDeg)},
      {"correction_max_mm", null_or(!r.corrections.empty(), figure(correction_max))},
      {"correction_window_min_mm",
       windows.empty() ? json(nullptr)
                       : figure(1e3 * *std::min_element(windows.begin(), windows.end()))},
      {"pen_tip_mm", null_or(!r.pen.empty(), mm3(r.pen_tip_offset))},
      {"pen_rms_mm", r.pen_calibration ? figure(r.pen_calibration->rms_residual_m * 1e3)
                                       : json(nullptr)},
      {"pen_tip_error_mm", ev.pen_tip_error_mm ? figure(*ev.pen_tip_error_mm) : json(nullptr)},
      {"tool_tcp_mm", mm3(r.T_toolbody_tcp.translation())},
      {"tool_rms_mm", r.tool_calibration ? figure(r.tool_calibration->rms_residual_m * 1e3)
                                         : json(nullptr)},
      {"tool_tcp_error_mm", ev.tool_tcp_error_mm ? figure(*ev.tool_tcp_error_mm) : json(nullptr)},
      {"scanner", scanner_calibration(r, ev)}};
}

json metrics(const core::PipelineResult& r, const Evaluation& ev) {
  json m;
  m["demonstrated"] = stats(ev.demonstrated);
  m["reconstructed"] = stats(ev.reconstructed);
  m["stages"] = {{"filtered", stats(ev.filtered)},
                 {"path_only", stage_stats(ev.path_only)},
                 {"registered", stage_stats(ev.registered)},
                 {"scan_edges_within_5mm", stage_stats(ev.scan_edges)}};
  m["executed_initial"] = stats(ev.executed_initial);
  m["executed_corrected"] = stats(ev.executed_corrected);
  m["orientation"] = ev.orientation_present
                         ? json{{"max_deg", figure(ev.orientation_max_deg)},
                                {"mean_deg", figure(ev.orientation_mean_deg)},
                                {"worst_target", ev.orientation_worst},
                                {"targets", ev.targets},
                                {"per_target_deg", series(ev.orientation_deg)}}
                         : json(nullptr);
  m["self_consistency"] = {{"initial", stats(ev.self_initial)},
                           {"corrected", stats(ev.self_corrected)}};
  m["registration"] = registration(r);
  json hidden = json::object(), dropped = json::object();
  for (const auto& v : ev.tracker_views) {
    hidden[v.body] = figure(v.partly_hidden);
    dropped[v.body] = figure(v.rays_dropped);
  }
  m["tracker_partly_hidden"] = hidden;
  m["tracker_rays_dropped"] = dropped;
  m["calibration"] = calibration(r, ev);
  m["program"] = {{"tool_spin_deg", figure(r.tool_spin_deg)},
                  {"max_target_turn_deg", figure(r.max_target_turn_rad * kDeg)},
                  {"joint_margin_deg", r.test_run.program.points.empty()
                                           ? json(nullptr)
                                           : figure(r.joint_margin_rad * kDeg)},
                  {"targets", r.targets.size()}};
  return m;
}
}  // namespace


json report_json(const LoadedScenario& ls, const core::PipelineResult& r, const Evaluation& ev,
                 const Expectations& ex, const std::optional<ReplayReport>& replay,
                 const std::optional<TrainingScore>& training, double wall_seconds) {
  json o;
  o["scenario"] = ls.scenario.name;
  o["seed"] = ls.scenario.seed;
  if (replay)
    o["replay"] = {{"recording", replay->recording},
                   {"overrides", replay->overrides},
                   {"replayed", replay->replayed},
                   {"not_replayed", replay->not_replayed},
                   {"diverged", text_or_null(replay->diverged)}};
  o["parameters"] = parameters_json(ls.pipeline, ls.setup);
  json stages = json::array();
  for (const auto& s : r.stages)
    stages.push_back({{"name", s.name}, {"seconds", figure(s.seconds)}, {"compute", s.compute}});
  o["stages"] = stages;
  o["compute_seconds"] = figure(r.compute_seconds);
  o["simulated_seconds"] = figure(r.simulated_seconds);
  o["wall_seconds"] = figure(wall_seconds);
  o["realtime_factor"] =
      wall_seconds > 0.0 ? figure(r.simulated_seconds / wall_seconds) : json(nullptr);
  o["error"] = text_or_null(r.error);
  o["failed_stage"] = text_or_null(r.failed_stage);
  o["fusion"] = r.fusion;
  o["warnings"] = r.warnings;
  o["scan_views"] = scan_views(r, ev);
  o["segments"] = segments(r);
  json merge = json::array();
  for (std::size_t k = 1; k < r.scans.size(); ++k) {
    const core::Scan& s = r.scans[k];
    merge.push_back({{"scan", k},
                     {"tracked_rms_mm", figure(s.merge_tracked_rms_m * 1e3)},
                     {"icp_rms_mm", figure(s.merge_rms_m * 1e3)},
                     {"applied", s.merge_applied},
                     {"move_mm", figure(s.merge_move_m * 1e3)}});
  }
  o["scan_merge"] = merge;
  o["metrics"] = metrics(r, ev);
  o["training"] = training ? json(training_json(*training, false)) : json(nullptr);
  json expect = json::object();
  for (const auto& [k, v] : ex.max) expect[k] = figure(v);
  o["expect"] = expect;
  o["misses"] = ev.misses;
  o["timing"] = ev.timing;
  o["pass"] = ev.pass;
  return o;
}

}  // namespace tracetwin::tools
