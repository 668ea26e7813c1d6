#include "training_score.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tracetwin::tools {

namespace {

struct OnCurve {
  double distance_m = 0.0, arc_m = 0.0;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(), tangent = Eigen::Vector3d::UnitX();
};

// The closest point of the polyline (closed: the last point joins the first); its arc length
// along it from `arc` (each point's), left 0 without.
OnCurve closest(const sim::TaskCurve& c, const std::vector<double>* arc, const Eigen::Vector3d& p) {
  OnCurve best;
  best.distance_m = 1e300;
  const std::size_t n = c.points.size();
  const std::size_t segments = c.closed ? n : n - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const std::size_t j = (i + 1) % n;
    const Eigen::Vector3d a = c.points[i], d = c.points[j] - a;
    const double l2 = d.squaredNorm();
    const double u = l2 > 0.0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
    const double dist = (a + u * d - p).norm();
    if (dist < best.distance_m) {
      best.distance_m = dist;
      best.arc_m = arc ? (*arc)[i] + u * std::sqrt(l2) : 0.0;
      Eigen::Vector3d nrm = (1.0 - u) * c.normals[i] + u * c.normals[j];
      best.normal = nrm.norm() > 0.0 ? nrm.normalized() : c.normals[i];
      if (l2 > 0.0) best.tangent = d / std::sqrt(l2);
    }
  }
  return best;
}

double part(double x, double ref) { return std::exp(-std::max(0.0, x) / ref); }

}  // namespace

std::string fixed_text(double v, int digits) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

TrainingScore score_demonstration(const std::vector<hal::RigidBodySample>& pen,
                                  const Eigen::Vector3d& tip_offset, const sim::TaskCurve& task,
                                  const TrainingParams& p) {
  if (task.points.size() < 2 || task.normals.size() != task.points.size())
    throw std::invalid_argument("training score: the task curve has fewer than 2 points");
  const std::vector<double> arc = task_arc_lengths(task);
  TrainingScore s;
  const double length = task.closed ? arc.back() : arc[task.points.size() - 1];
  s.task_length_mm = length * 1e3;
  const Eigen::Vector3d axis_in_pen = -tip_offset.normalized();  // from the tip to the body

  struct Sample {
    double t;
    Eigen::Vector3d tip;
    OnCurve on;
    double tilt_deg;
    Eigen::Vector3d axis_local;  // the pen's axis in the task's (tangent, binormal, normal)
  };
  std::vector<Sample> all;
  for (const auto& f : pen) {
    if (!f.valid) continue;
    const Eigen::Vector3d tip = f.pose * tip_offset;
    const OnCurve on = closest(task, &arc, tip);
    const Eigen::Vector3d a = f.pose.linear() * axis_in_pen;
    const double tilt = std::acos(std::clamp(a.dot(on.normal), -1.0, 1.0)) * 180.0 / M_PI;
    const Eigen::Vector3d t = (on.tangent - on.tangent.dot(on.normal) * on.normal).normalized();
    const Eigen::Vector3d local(a.dot(t), a.dot(on.normal.cross(t)), a.dot(on.normal));
    all.push_back({f.time_s, tip, on, tilt, local});
  }
  // From the first sample on the task to the last: what happens in between is all the take's.
  std::size_t first = all.size(), last = 0;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].on.distance_m <= p.on_task_mm * 1e-3) {
      first = std::min(first, i);
      last = i;
    }
  if (first >= all.size())
    throw std::invalid_argument("training score: no pen sample came within " +
                                fixed_text(p.on_task_mm, 0) + " mm of the task");
  std::vector<Sample> take(all.begin() + static_cast<std::ptrdiff_t>(first),
                           all.begin() + static_cast<std::ptrdiff_t>(last) + 1);

  // The hand's speed: positions averaged over the smoothing window, differenced across it.
  const std::size_t n = take.size();
  std::vector<Eigen::Vector3d> smooth(n);
  {
    std::size_t lo = 0, hi = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      while (hi < n && take[hi].t <= take[i].t + 0.5 * p.smoothing_s) sum += take[hi++].tip;
      while (take[lo].t < take[i].t - 0.5 * p.smoothing_s) sum -= take[lo++].tip;
      smooth[i] = sum / static_cast<double>(hi - lo);
    }
  }
  std::vector<double> speed(n, 0.0);
  {
    std::size_t lo = 0, hi = 0;
    for (std::size_t i = 0; i < n; ++i) {
      while (hi + 1 < n && take[hi].t < take[i].t + 0.5 * p.smoothing_s) ++hi;
      while (take[lo].t < take[i].t - 0.5 * p.smoothing_s) ++lo;
      const double dt = take[hi].t - take[lo].t;
      speed[i] = dt > 0.0 ? (smooth[hi] - smooth[lo]).norm() / dt * 1e3 : 0.0;  // mm/s
    }
  }
  // The demonstration proper: from the first move to the last (the holds at the start and the
  // end are not pauses).
  std::size_t m0 = n, m1 = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (speed[i] >= p.still_mm_s) m0 = std::min(m0, i), m1 = i;
  if (m0 >= n) m0 = 0, m1 = n - 1;
  s.duration_s = take[m1].t - take[m0].t;

  double sum_dev = 0.0;
  std::vector<bool> bins(static_cast<std::size_t>(std::ceil(s.task_length_mm)) + 1, false);
  double min_arc = 1e300, max_arc = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = take[i].on.distance_m * 1e3, a = take[i].on.arc_m * 1e3;
    s.arc_mm.push_back(a);
    s.deviation_mm.push_back(d);
    s.time_s.push_back(take[i].t - take.front().t);
    sum_dev += d;
    if (d > s.deviation_max_mm) s.deviation_max_mm = d, s.worst_at_mm = a;
    if (d <= p.on_task_mm) {
      bins[std::min(bins.size() - 1, static_cast<std::size_t>(a))] = true;
      min_arc = std::min(min_arc, a);
      max_arc = std::max(max_arc, a);
    }
  }
  s.samples = n;
  s.deviation_mean_mm = sum_dev / static_cast<double>(n);
  s.coverage = static_cast<double>(std::count(bins.begin(), bins.end(), true)) /
               static_cast<double>(bins.size());
  if (!task.closed) {
    s.start_gap_mm = std::max(0.0, min_arc);
    s.end_gap_mm = std::max(0.0, s.task_length_mm - max_arc);
  }

  // Speed and tilt while moving; pauses inside the demonstration.
  // The tilt's steadiness: the pen axis's spread about its mean direction, in the task's own
  // frame (a tilt that swings sideways at a constant angle from the normal counts too).
  double vs = 0.0, vs2 = 0.0, ts = 0.0;
  Eigen::Vector3d mean_axis = Eigen::Vector3d::Zero();
  int moving = 0;
  for (std::size_t i = m0; i <= m1; ++i) {
    ts += take[i].tilt_deg;
    mean_axis += take[i].axis_local;
    // Speeds within the smoothing window of the first and last move are the window's own ramp.
    if (speed[i] < p.still_mm_s || take[i].t < take[m0].t + p.smoothing_s ||
        take[i].t > take[m1].t - p.smoothing_s)
      continue;
    vs += speed[i], vs2 += speed[i] * speed[i];
    ++moving;
  }
  const double k = static_cast<double>(m1 - m0 + 1);
  s.tilt_mean_deg = ts / k;
  mean_axis.normalize();
  double spread2 = 0.0;
  for (std::size_t i = m0; i <= m1; ++i) {
    const double c = std::clamp(take[i].axis_local.normalized().dot(mean_axis), -1.0, 1.0);
    spread2 += std::pow(std::acos(c) * 180.0 / M_PI, 2);
  }
  s.tilt_std_deg = std::sqrt(spread2 / k);
  if (moving > 0) {
    s.speed_mean_mm_s = vs / moving;
    const double var = std::max(0.0, vs2 / moving - s.speed_mean_mm_s * s.speed_mean_mm_s);
    s.speed_cv = s.speed_mean_mm_s > 0.0 ? std::sqrt(var) / s.speed_mean_mm_s : 0.0;
  }
  for (std::size_t i = m0; i <= m1;) {
    if (speed[i] >= p.still_mm_s) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j <= m1 && speed[j] < p.still_mm_s) ++j;
    const double still = take[std::min(j, m1)].t - take[i].t;
    if (still >= p.pause_min_s) ++s.pauses, s.paused_s += still;
    i = j;
  }

  // The parts and their weights: staying on the task counts most, as it is what the pipeline
  // cannot mend where the scan shows no edge (a path over a face, REFERENCE.md §4's hand).
  double band = 0.0;  // mm/s outside the advised speeds
  if (s.speed_mean_mm_s > p.speed_max_mm_s) band = s.speed_mean_mm_s - p.speed_max_mm_s;
  if (s.speed_mean_mm_s < p.speed_min_mm_s) band = p.speed_min_mm_s - s.speed_mean_mm_s;
  s.parts = {
      {"deviation_mean", part(s.deviation_mean_mm, p.deviation_mean_ref_mm), 0.3},
      {"deviation_max", part(s.deviation_max_mm, p.deviation_max_ref_mm), 0.2},
      {"coverage", part(s.start_gap_mm + s.end_gap_mm, p.coverage_ref_mm) * s.coverage, 0.15},
      {"speed", part(s.speed_cv, p.speed_cv_ref) * part(band, p.speed_min_mm_s / 0.693), 0.15},
      {"tilt", part(s.tilt_std_deg, p.tilt_std_ref_deg), 0.1},
      {"pauses", part(s.paused_s, p.pause_ref_s), 0.1},
  };
  double total = 0.0, weights = 0.0;
  for (const auto& q : s.parts) total += q.value * q.weight, weights += q.weight;
  s.score = 100.0 * total / weights;

  // Hints: the worst stretches off the task first, then the rest.
  struct Stretch {
    double from, to, max;
  };
  std::vector<Stretch> off;
  constexpr double kMergeMm = 5.0;
  for (std::size_t i = 0; i < n;) {
    if (s.deviation_mm[i] <= p.deviation_hint_mm) {
      ++i;
      continue;
    }
    Stretch st{s.arc_mm[i], s.arc_mm[i], 0.0};
    std::size_t j = i;
    while (j < n && s.deviation_mm[j] > p.deviation_hint_mm) {
      st.from = std::min(st.from, s.arc_mm[j]);
      st.to = std::max(st.to, s.arc_mm[j]);
      st.max = std::max(st.max, s.deviation_mm[j]);
      ++j;
    }
    // A stretch that picks up within a few mm of where the last one ended is the same one
    // (the tremor takes the tip back and forth across the threshold).
    if (!off.empty() && st.from <= off.back().to + kMergeMm && st.to >= off.back().from - kMergeMm) {
      off.back().from = std::min(off.back().from, st.from);
      off.back().to = std::max(off.back().to, st.to);
      off.back().max = std::max(off.back().max, st.max);
    } else {
      off.push_back(st);
    }
    i = j;
  }
  std::sort(off.begin(), off.end(), [](const Stretch& a, const Stretch& b) { return a.max > b.max; });
  for (std::size_t i = 0; i < off.size() && i < 3; ++i)
    s.hints.push_back("you left the task by " + fixed_text(off[i].max, 1) + " mm between " +
                      fixed_text(off[i].from, 0) + " and " +
                      fixed_text(std::max(off[i].to, off[i].from + 1), 0) + " mm along it");
  if (off.size() > 3)
    s.hints.push_back("and " + std::to_string(off.size() - 3) + " more stretches beyond " +
                      fixed_text(p.deviation_hint_mm, 1) + " mm");
  const std::string advised =
      fixed_text(p.speed_min_mm_s, 0) + "-" + fixed_text(p.speed_max_mm_s, 0) + " mm/s advised";
  if (s.speed_mean_mm_s > p.speed_max_mm_s)
    s.hints.push_back("slow down: " + fixed_text(s.speed_mean_mm_s, 0) + " mm/s against " +
                      advised);
  else if (moving > 0 && s.speed_mean_mm_s < p.speed_min_mm_s)
    s.hints.push_back("speed up: " + fixed_text(s.speed_mean_mm_s, 0) + " mm/s against " + advised);
  if (s.speed_cv > p.speed_cv_ref * 0.693)
    s.hints.push_back("keep a steadier speed: it varied by " + fixed_text(100.0 * s.speed_cv, 0) +
                      " % (standard deviation over mean)");
  const double gap_hint = p.coverage_ref_mm * 0.693;
  if (s.start_gap_mm > gap_hint)
    s.hints.push_back("start at the task's start: you began " + fixed_text(s.start_gap_mm, 1) +
                      " mm after it");
  if (s.end_gap_mm > gap_hint)
    s.hints.push_back("go on to the task's end: you stopped " + fixed_text(s.end_gap_mm, 1) +
                      " mm short of it");
  if (s.tilt_std_deg > p.tilt_std_ref_deg * 0.693)
    s.hints.push_back("hold the pen at a steadier tilt: it varied by " +
                      fixed_text(s.tilt_std_deg, 1) + "° (standard deviation) about " +
                      fixed_text(s.tilt_mean_deg, 0) + "°");
  if (s.pauses > 0)
    s.hints.push_back("you paused " + std::to_string(s.pauses) +
                      (s.pauses == 1 ? " time" : " times") + " (" + fixed_text(s.paused_s, 1) +
                      " s in all): keep the pen moving");
  return s;
}

std::vector<double> task_arc_lengths(const sim::TaskCurve& task) {
  std::vector<double> arc(task.points.size() + 1, 0.0);
  for (std::size_t i = 1; i <= task.points.size(); ++i) {
    const std::size_t k = i % task.points.size();
    if (i == task.points.size() && !task.closed) break;
    arc[i] = arc[i - 1] + (task.points[k] - task.points[i - 1]).norm();
  }
  return arc;
}

TaskPlace place_on_task(const sim::TaskCurve& task, const std::vector<double>& arc,
                        const Eigen::Vector3d& p) {
  if (task.points.size() < 2 || task.normals.size() != task.points.size()) return {};
  const OnCurve on = closest(task, &arc, p);
  return {on.distance_m, on.arc_m};
}

nlohmann::json training_json(const TrainingScore& s, bool with_series) {
  using nlohmann::json;
  json parts = json::object();
  for (const auto& q : s.parts) parts[q.name] = {{"value", q.value}, {"weight", q.weight}};
  json j = {{"score", s.score},
            {"parts", parts},
            {"samples", s.samples},
            {"duration_s", s.duration_s},
            {"task_length_mm", s.task_length_mm},
            {"deviation_max_mm", s.deviation_max_mm},
            {"deviation_mean_mm", s.deviation_mean_mm},
            {"worst_at_mm", s.worst_at_mm},
            {"start_gap_mm", s.start_gap_mm},
            {"end_gap_mm", s.end_gap_mm},
            {"coverage", s.coverage},
            {"speed_mean_mm_s", s.speed_mean_mm_s},
            {"speed_cv", s.speed_cv},
            {"tilt_mean_deg", s.tilt_mean_deg},
            {"tilt_std_deg", s.tilt_std_deg},
            {"pauses", s.pauses},
            {"paused_s", s.paused_s},
            {"hints", s.hints}};
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  if (s.outcome.present)
    j["outcome"] = {{"reconstructed_max_mm", opt(s.outcome.reconstructed_max_mm)},
                    {"executed_corrected_max_mm", opt(s.outcome.executed_corrected_max_mm)},
                    {"executed_corrected_mean_mm", opt(s.outcome.executed_corrected_mean_mm)},
                    {"pass", s.outcome.pass},
                    {"failed_stage", s.outcome.failed_stage.empty()
                                         ? json(nullptr)
                                         : json(s.outcome.failed_stage)}};
  else
    j["outcome"] = nullptr;
  if (with_series) j["series"] = {{"time_s", s.time_s}, {"arc_mm", s.arc_mm}, {"deviation_mm", s.deviation_mm}};
  return j;
}

std::string training_text(const TrainingScore& s) {
  std::ostringstream o;
  o << "score " << fixed_text(s.score, 1) << " / 100 (deviation max "
    << fixed_text(s.deviation_max_mm, 2) << " mm, mean " << fixed_text(s.deviation_mean_mm, 2)
    << " mm; speed " << fixed_text(s.speed_mean_mm_s, 0) << " mm/s, varied "
    << fixed_text(100.0 * s.speed_cv, 0) << " %; tilt " << fixed_text(s.tilt_mean_deg, 0) << "° ± "
    << fixed_text(s.tilt_std_deg, 1) << "°; " << s.pauses << " pauses)\n";
  for (const auto& q : s.parts)
    o << "  " << q.name << ": " << fixed_text(q.value, 2) << " (weight " << fixed_text(q.weight, 2)
      << ")\n";
  if (s.outcome.present) {
    o << "  outcome: ";
    if (!s.outcome.failed_stage.empty())
      o << "the run stopped in stage '" << s.outcome.failed_stage << "'";
    else
      o << (s.outcome.pass ? "within bounds" : "missed a bound") << ", reconstructed max "
        << (s.outcome.reconstructed_max_mm ? fixed_text(*s.outcome.reconstructed_max_mm, 2) : "-")
        << " mm, executed corrected max "
        << (s.outcome.executed_corrected_max_mm
                ? fixed_text(*s.outcome.executed_corrected_max_mm, 2)
                : "-")
        << " mm";
    o << "\n";
  }
  if (s.hints.empty()) o << "hint: a clean take, nothing to mend\n";
  for (const auto& h : s.hints) o << "hint: " << h << "\n";
  return o.str();
}

}  // namespace tracetwin::tools
