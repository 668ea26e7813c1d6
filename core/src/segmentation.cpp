#include <algorithm>
#include <cmath>
#include <limits>

#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

std::string to_string(SegmentClass c) {
  switch (c) {
    case SegmentClass::Straight:
      return "straight";
    case SegmentClass::CircularArc:
      return "circular_arc";
    case SegmentClass::Curved:
      return "curved";
  }
  return "?";
}

namespace {

// Mean spacing of the path, for converting lengths to index counts.
double mean_spacing(const Points& p) {
  return polyline_length(p) / static_cast<double>(std::max<std::size_t>(1, p.size() - 1));
}

// The differentiation indicator (thesis §6.3): dot product of the unit chords into and out of
// point i, each `k` points long.
std::vector<double> direction_dots(const Points& p, std::size_t k) {
  std::vector<double> dot(p.size(), 1.0);
  for (std::size_t i = k; i + k < p.size(); ++i) {
    const Eigen::Vector3d a = p[i] - p[i - k], b = p[i + k] - p[i];
    if (a.norm() > 0.0 && b.norm() > 0.0) dot[i] = a.normalized().dot(b.normalized());
  }
  return dot;
}

// The PCA indicator (eq. 6.3): FVE = λ1/(λ1+λ2) of the contiguous neighbours within r.
std::vector<double> fve_indicator(const Points& p, double r) {
  std::vector<double> fve(p.size(), 1.0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::size_t lo = i, hi = i;
    while (lo > 0 && (p[lo - 1] - p[i]).norm() <= r) --lo;
    while (hi + 1 < p.size() && (p[hi + 1] - p[i]).norm() <= r) ++hi;
    if (hi - lo + 1 < 5 || lo == 0 || hi + 1 == p.size()) continue;  // one-sided: undefined
    const Pca c = pca(p, lo, hi + 1);
    const double s = c.variances[0] + c.variances[1];
    if (s > 0.0) fve[i] = c.variances[0] / s;
  }
  return fve;
}

// Moves a break to the corner: fit lines to the points on each side (outside the indicator's
// own window) and take the path point nearest to where the two lines pass closest.
std::size_t refine_to_corner(const Points& p, std::size_t i, std::size_t skip, std::size_t win,
                             std::size_t lo_limit, std::size_t hi_limit) {
  if (i < lo_limit + skip + 2 || i + skip + 2 > hi_limit) return i;
  const std::size_t a1 = i - skip, a0 = (a1 > lo_limit + win) ? a1 - win : lo_limit;
  const std::size_t b0 = i + skip, b1 = std::min(hi_limit, b0 + win);
  if (a1 < a0 + 2 || b1 < b0 + 2) return i;
  const LineFit la = fit_line(p, a0, a1 + 1), lb = fit_line(p, b0, b1);
  Eigen::Vector3d corner;
  if (!closest_approach(la, lb, corner)) return i;  // nearly parallel: keep the minimum
  std::size_t best = i;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t j = i - skip; j <= i + skip; ++j) {
    const double dj = (p[j] - corner).squaredNorm();
    if (dj < best_d) best_d = dj, best = j;
  }
  return best;
}

}  // namespace

std::vector<std::size_t> find_breaks(const Points& path, const SegmentParams& sp,
                                     std::vector<double>* indicator_out) {
  if (path.size() < 3) {
    throw StageError("segment", "a path of " + std::to_string(path.size()) +
                                    " points cannot be segmented (needs at least 3)");
  }
  const double h = mean_spacing(path);
  if (!(h > 0.0)) throw StageError("segment", "all points of the path coincide");
  const bool diff = sp.method == SegmentParams::Method::Differentiation;
  const std::size_t k =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(sp.baseline_m / h)));
  const std::vector<double> ind =
      diff ? direction_dots(path, k) : fve_indicator(path, sp.fve_radius_m);
  const double threshold = diff ? sp.min_dot : sp.fve_threshold;
  const std::size_t skip =
      diff ? k : std::max<std::size_t>(1, static_cast<std::size_t>(sp.fve_radius_m / h));
  const std::size_t win =
      std::max<std::size_t>(3, static_cast<std::size_t>(std::lround(sp.refine_window_m / h)));
  if (indicator_out) *indicator_out = ind;

  // Each run below the threshold is one candidate; its minimum is the raw break.
  struct Candidate {
    std::size_t index;
    double strength;  // how far below the threshold
  };
  std::vector<Candidate> cand;
  for (std::size_t i = 0; i < ind.size();) {
    if (ind[i] >= threshold) {
      ++i;
      continue;
    }
    std::size_t best = i;
    while (i < ind.size() && ind[i] < threshold) {
      if (ind[i] < ind[best]) best = i;
      ++i;
    }
    cand.push_back({best, threshold - ind[best]});
  }
  // Strongest first; keep a break only if it leaves segments of at least min_segment.
  std::sort(cand.begin(), cand.end(),
            [](const Candidate& a, const Candidate& b) { return a.strength > b.strength; });
  std::vector<std::size_t> breaks;
  const std::size_t min_pts =
      std::max<std::size_t>(2, static_cast<std::size_t>(std::lround(sp.min_segment_m / h)));
  for (const auto& c : cand) {
    // Limits for refinement: the neighbouring accepted breaks (or the ends).
    std::size_t lo = 0, hi = path.size();
    for (auto b : breaks) {
      if (b < c.index) lo = std::max(lo, b);
      if (b > c.index) hi = std::min(hi, b);
    }
    const std::size_t r = refine_to_corner(path, c.index, skip, win, lo, hi);
    bool ok = r >= min_pts && r + min_pts < path.size();
    for (auto b : breaks) ok = ok && (r > b ? r - b : b - r) >= min_pts;
    if (ok) breaks.push_back(r);
  }
  std::sort(breaks.begin(), breaks.end());
  return breaks;
}

std::vector<Segment> segment_and_classify(const Points& path, const SegmentParams& sp,
                                          const ClassifyParams& cp) {
  const std::vector<std::size_t> breaks = find_breaks(path, sp);
  std::vector<std::size_t> ends{0};
  ends.insert(ends.end(), breaks.begin(), breaks.end());
  ends.push_back(path.size() - 1);
  auto classify = [&](Segment& seg) {
    const std::size_t a = seg.first, b = seg.last + 1;
    const Pca c = pca(path, a, b);
    const double l12 = c.variances[0] + c.variances[1];
    seg.fve2 = l12 > 0.0 ? c.variances[1] / l12 : 0.0;
    seg.line = fit_line(path, a, b);
    seg.line_rms_m = seg.line.rms_m;
    seg.circle_rms_m = std::numeric_limits<double>::infinity();
    if (seg.size() >= 3) {
      try {
        seg.circle = fit_circle(path, a, b);
        seg.circle_rms_m = seg.circle.rms_m;
      } catch (const std::invalid_argument&) {
        // Collinear points: no circle; the line is the answer.
      }
    }
    const bool fve_straight = seg.fve2 < cp.fve2_max;
    const bool residual_straight = seg.line_rms_m < cp.line_fit_max_m &&
                                   seg.line_rms_m < cp.line_circle_ratio * seg.circle_rms_m;
    if (fve_straight || residual_straight) {
      seg.kind = SegmentClass::Straight;
    } else if (seg.circle_rms_m < cp.circle_rms_max_m &&
               seg.circle_rms_m < cp.circle_rms_ratio * seg.circle.radius_m) {
      seg.kind = SegmentClass::CircularArc;
    } else {
      seg.kind = SegmentClass::Curved;
    }
  };
  std::vector<Segment> out;
  for (std::size_t s = 0; s + 1 < ends.size(); ++s) {
    Segment seg;
    seg.first = ends[s];
    seg.last = ends[s + 1];
    classify(seg);
    // A break between two straight segments that lie on one line is the hand's noise, not a
    // corner: merge them when their directions agree within merge_collinear and the line
    // through both still fits (the residual test).
    if (!out.empty() && cp.merge_collinear_rad > 0.0 && seg.kind == SegmentClass::Straight &&
        out.back().kind == SegmentClass::Straight &&
        std::abs(seg.line.direction.dot(out.back().line.direction)) >
            std::cos(cp.merge_collinear_rad)) {
      Segment joined;
      joined.first = out.back().first;
      joined.last = seg.last;
      classify(joined);
      if (joined.kind == SegmentClass::Straight && joined.line_rms_m < cp.line_fit_max_m) {
        out.back() = joined;
        continue;
      }
    }
    out.push_back(seg);
  }
  return out;
}

}  // namespace tracetwin::core
