#include "evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::tools {

ErrorStats error_stats(const core::Points& points, const core::Points& reference) {
  ErrorStats e;
  if (points.empty() || reference.size() < 2) return e;
  const core::DistanceStats d = core::distances_to_polyline(points, reference);
  e.present = true;
  e.points = points.size();
  e.max_mm = d.max_m * 1e3;
  e.mean_mm = d.mean_m * 1e3;
  // Each point's place along the reference (its closest point's arc length there): the
  // report's plots of every path then share one axis, the true curve's.
  double ss = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    ss += d.distances_m[i] * d.distances_m[i];
    e.arc_mm.push_back(core::closest_on_polyline(points[i], reference).arc_length_m * 1e3);
    e.error_mm.push_back(d.distances_m[i] * 1e3);
  }
  e.rms_mm = std::sqrt(ss / static_cast<double>(points.size())) * 1e3;
  return e;
}

ErrorStats error_stats(const core::Points& points, const core::Points& reference,
                       const std::vector<Eigen::Vector3d>& normals) {
  ErrorStats e = error_stats(points, reference);
  if (!e.present || normals.size() != reference.size() || reference.size() < 2) return e;
  double sum = 0.0;
  for (const auto& p : points) {
    const core::PolylinePoint c = core::closest_on_polyline(p, reference);
    // The normal of the closer end of the segment the closest point lies on.
    std::size_t i = 0;
    double best = 1e18;
    for (std::size_t k = 0; k < reference.size(); ++k) {
      const double d = (reference[k] - c.point).squaredNorm();
      if (d < best) best = d, i = k;
    }
    const double h = std::abs((p - c.point).dot(normals[i])) * 1e3;
    e.normal_max_mm = std::max(e.normal_max_mm, h);
    sum += h;
  }
  e.normal_present = true;
  e.normal_mean_mm = sum / static_cast<double>(points.size());
  return e;
}

std::vector<std::string> expectation_keys() {
  std::vector<std::string> k;
  for (const char* m : {"demonstrated", "reconstructed", "executed_initial", "executed_corrected",
                        "self_consistency_initial", "self_consistency_corrected"})
    for (const char* s : {"max_mm", "mean_mm", "rms_mm"}) k.push_back(std::string(m) + "_" + s);
  for (const char* m : {"reconstructed", "executed_corrected"})
    for (const char* s : {"normal_max_mm", "normal_mean_mm"}) k.push_back(std::string(m) + "_" + s);
  for (const char* x : {"orientation_max_deg", "orientation_mean_deg", "compute_seconds",
                        "registration_rms_mm", "calibration_rms_mm"})
    k.emplace_back(x);
  return k;
}

Expectations load_expectations(hal::ConfigSection s) {
  Expectations e;
  for (const auto& k : expectation_keys())
    if (s.has(k)) e.max[k] = s.number(k, 0.0, 0.0, 1e9);
  s.finish();  // anything else is an unknown key
  return e;
}

TruthRecorder::TruthRecorder(std::shared_ptr<sim::World> world) : world_(std::move(world)) {
  if (!world_) return;  // a real cell: progress only, no truth
  truth_ = std::make_shared<sim::GroundTruth>(world_);
  std::weak_ptr<sim::GroundTruth> t = truth_;
  std::weak_ptr<State> st = state_;
  // Samples the true TCP every physics step while a run is on the path.
  world_->add_hook([t, st](sim::World&) {
    const auto s = st.lock();
    const auto g = t.lock();
    if (!s || !g || s->active.empty()) return;
    s->tcp[s->active].push_back(g->tcp().translation());
  });
}
void TruthRecorder::stage_started(const std::string& stage) {
  if (progress) std::cerr << "tracetwin: " << stage << " ..." << std::flush;
  if (on_stage) on_stage(stage, true);
  if (also) also->stage_started(stage);
}
void TruthRecorder::stage_finished(const std::string& stage, double seconds) {
  if (progress) {
    std::cerr.precision(3);
    std::cerr << " " << std::fixed << seconds << " s\n" << std::defaultfloat;
  }
  if (on_stage) on_stage(stage, false);
  if (also) also->stage_finished(stage, seconds);
}
void TruthRecorder::stage_failed(const std::string& stage) {
  if (progress) std::cerr << " failed\n";
  if (on_stage) on_stage(stage, false);
  if (also) also->stage_failed(stage);
}
void TruthRecorder::on_path(const std::string& run, bool active) {
  state_->active = active ? run : std::string();
  if (also) also->on_path(run, active);
}

namespace {
void put(std::map<std::string, double>& f, const std::string& name, const ErrorStats& e) {
  if (!e.present) return;
  f[name + "_max_mm"] = e.max_mm;
  f[name + "_mean_mm"] = e.mean_mm;
  f[name + "_rms_mm"] = e.rms_mm;
  if (!e.normal_present) return;
  f[name + "_normal_max_mm"] = e.normal_max_mm;
  f[name + "_normal_mean_mm"] = e.normal_mean_mm;
}
core::Points valid_tips(const std::vector<core::TipSample>& s) {
  core::Points p;
  for (const auto& x : s)
    if (x.valid) p.push_back(x.position);
  return p;
}
core::Points positions(const std::vector<Eigen::Isometry3d>& T) {
  core::Points p;
  for (const auto& t : T) p.push_back(t.translation());
  return p;
}
}  // namespace

// The mean signed offset of `points` from the curve, along its normal and binormal.
void add_offsets(ErrorStats& e, const core::Points& points, const sim::TaskCurve& truth) {
  if (!e.present || points.empty() || truth.points.size() < 2) return;
  double n_sum = 0.0, b_sum = 0.0;
  for (const auto& p : points) {
    const core::PolylinePoint c = core::closest_on_polyline(p, truth.points);
    std::size_t i = 0;
    double best = 1e18;
    for (std::size_t k = 0; k < truth.points.size(); ++k) {
      const double d = (truth.points[k] - c.point).squaredNorm();
      if (d < best) best = d, i = k;
    }
    const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(truth.points.size() - 1, i + 1);
    const Eigen::Vector3d t = (truth.points[b] - truth.points[a]).normalized();
    const Eigen::Vector3d n = truth.normals[i];
    const Eigen::Vector3d d = p - c.point;
    n_sum += d.dot(n);
    b_sum += d.dot(t.cross(n).normalized());
  }
  e.offset_present = true;
  e.offset_normal_mm = 1e3 * n_sum / static_cast<double>(points.size());
  e.offset_binormal_mm = 1e3 * b_sum / static_cast<double>(points.size());
}

Evaluation evaluate(const core::PipelineResult& r, const sim::TaskCurve* truth_p,
                    const sim::TaskCurve* truth_now_p, const TruthRecorder& rec,
                    double test_offset_m, const Expectations& expect) {
  Evaluation ev;
  const sim::TaskCurve none;
  const sim::TaskCurve& truth = truth_p ? *truth_p : none;
  const sim::TaskCurve& truth_now = truth_now_p ? *truth_now_p : none;
  if (truth_p) {
    core::Points offset_truth;
    for (std::size_t i = 0; i < truth_now.points.size(); ++i)
      offset_truth.push_back(truth_now.points[i] + test_offset_m * truth_now.normals[i]);
    ev.demonstrated = error_stats(valid_tips(r.demonstrated), truth.points);
    ev.reconstructed = error_stats(r.reconstructed, truth.points, truth.normals);
    ev.filtered = error_stats(r.filtered.positions, truth.points);
    ev.path_only = error_stats(r.path_reconstructed, truth.points);
    ev.registered = error_stats(r.registered, truth.points);
    // The scan's corner points within 5 mm of the truth's span (the edge the path follows).
    core::Points near;
    for (const auto& e : r.edges) {
      const core::PolylinePoint c = core::closest_on_polyline(e, truth.points);
      if (c.distance_m < 5e-3) near.push_back(e);
    }
    ev.scan_edges = error_stats(near, truth.points);
    add_offsets(ev.path_only, r.path_reconstructed, truth);
    add_offsets(ev.registered, r.registered, truth);
    add_offsets(ev.scan_edges, near, truth);
    if (auto it = rec.tcp().find("test run"); it != rec.tcp().end())
      ev.executed_initial = error_stats(it->second, offset_truth);
    if (auto it = rec.tcp().find("final run"); it != rec.tcp().end())
      ev.executed_corrected = error_stats(it->second, truth_now.points, truth_now.normals);
  }
  if (!r.test_run.measured.empty())
    ev.self_initial = error_stats(r.test_run.measured, positions(r.test_run.targets));
  if (!r.final_run.measured.empty())
    ev.self_corrected =
        error_stats(r.final_run.measured, positions(r.execution_targets));  // the desired path
  // Orientation: the assigned normal (−z of each target frame) against the true normal at the
  // nearest true point.
  if (!r.targets.empty() && truth.points.size() >= 2) {
    double sum = 0.0;
    for (std::size_t t = 0; t < r.targets.size(); ++t) {
      const Eigen::Isometry3d& T = r.targets[t];
      std::size_t best = 0;
      double bd = 1e18;
      for (std::size_t i = 0; i < truth.points.size(); ++i) {
        const double d = (truth.points[i] - T.translation()).squaredNorm();
        if (d < bd) bd = d, best = i;
      }
      const Eigen::Vector3d n = -T.linear().col(2);
      const double a = std::acos(std::clamp(n.dot(truth.normals[best]), -1.0, 1.0)) * 180.0 / M_PI;
      ev.orientation_deg.push_back(a);
      if (a > ev.orientation_max_deg) ev.orientation_worst = t;
      ev.orientation_max_deg = std::max(ev.orientation_max_deg, a);
      sum += a;
    }
    ev.orientation_mean_deg = sum / static_cast<double>(r.targets.size());
    ev.targets = r.targets.size();
    ev.orientation_present = true;
  }
  auto& f = ev.figures;
  put(f, "demonstrated", ev.demonstrated);
  put(f, "reconstructed", ev.reconstructed);
  put(f, "executed_initial", ev.executed_initial);
  put(f, "executed_corrected", ev.executed_corrected);
  put(f, "self_consistency_initial", ev.self_initial);
  put(f, "self_consistency_corrected", ev.self_corrected);
  if (ev.orientation_present) {
    f["orientation_max_deg"] = ev.orientation_max_deg;
    f["orientation_mean_deg"] = ev.orientation_mean_deg;
  }
  f["compute_seconds"] = r.compute_seconds;
  if (std::isfinite(r.registration.rms_m) && r.registration.starts > 0)
    f["registration_rms_mm"] = r.registration.rms_m * 1e3;
  f["calibration_rms_mm"] = r.robot_calibration.rms_position_m * 1e3;
  ev.pass = r.failed_stage.empty() && r.error.empty();
  for (const auto& [key, bound] : expect.max) {
    const auto it = f.find(key);
    if (key == "compute_seconds") {
      // Wall time depends on the machine and its load: reported against the budget, never a
      // verdict (tools/bench measures speed).
      if (it != f.end() && !(it->second <= bound))
        ev.timing.push_back("compute " + std::to_string(it->second) + " s over the budget of " +
                            std::to_string(bound) + " s (not a verdict: wall time)");
    } else if (it == f.end()) {
      ev.misses.push_back(key + (truth_p ? ": not measured (the run stopped before it)"
                                         : ": not measurable on a real cell (no ground truth)"));
      ev.pass = false;
    } else if (!(it->second <= bound)) {
      ev.misses.push_back(key + ": " + std::to_string(it->second) + " > " + std::to_string(bound));
      ev.pass = false;
    }
  }
  return ev;
}

}  // namespace tracetwin::tools
