#include "tracetwin/core/path.hpp"

#include <cmath>
#include <sstream>

#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

namespace {
// tip_path: a sample whose mean marker error is over this many times the take's median.
constexpr double kMarkerErrorOutlier = 3.0;
}  // namespace

std::vector<TipSample> tip_path(const std::vector<hal::RigidBodySample>& pen,
                                const Eigen::Vector3d& tip_offset_pen) {
  // A pose that fits its markers far worse than the take's typical one took a reflection for a
  // marker or a half-hidden marker's shifted centroid: a gap, not a sample (as Tracker::measure
  // treats a held body's frames).
  std::vector<double> err;
  for (const auto& s : pen)
    if (s.valid) err.push_back(s.mean_marker_error_m);
  const double err_lim = err.empty() ? 0.0 : kMarkerErrorOutlier * median(err);
  std::vector<TipSample> out;
  out.reserve(pen.size());
  for (const auto& s : pen) {
    TipSample t;
    t.time_s = s.time_s;
    t.valid = s.valid && !(err_lim > 0.0 && s.mean_marker_error_m > err_lim);
    if (s.valid) t.position = s.pose * tip_offset_pen;
    out.push_back(t);
  }
  return out;
}

Points resample(const Points& path, double spacing_m) {
  if (path.empty()) throw StageError("resample", "the path is empty");
  if (!(spacing_m > 0.0)) {
    throw StageError("resample", "the spacing must be > 0, got " + std::to_string(spacing_m));
  }
  Points out{path.front()};
  const double d2 = spacing_m * spacing_m;
  std::size_t j = 1;  // the next input point not yet passed
  while (j < path.size()) {
    const Eigen::Vector3d a = out.back();
    while (j < path.size() && (path[j] - a).squaredNorm() < d2) ++j;  // still inside the sphere
    if (j == path.size()) break;
    // path[j] is outside the sphere around a; a lies on or before the segment [path[j-1],
    // path[j]]. The forward crossing is the larger root of |p0 + t·seg − a|² = d².
    const Eigen::Vector3d p0 = path[j - 1];
    const Eigen::Vector3d seg = path[j] - p0, w = p0 - a;
    const double A = seg.squaredNorm(), B = 2.0 * seg.dot(w), C = w.squaredNorm() - d2;
    const double disc = std::max(0.0, B * B - 4.0 * A * C);
    const double t = A > 0.0 ? std::clamp((-B + std::sqrt(disc)) / (2.0 * A), 0.0, 1.0) : 1.0;
    out.push_back(p0 + t * seg);  // the walk goes on from here, on the same segment
  }
  // Keep the demonstrated end: append it, or move the last point onto it if it is closer than
  // a quarter spacing. The final interval is thus within [0.25, 1.25] spacing.
  const double rest = (path.back() - out.back()).norm();
  if (out.size() > 1 && rest < 0.25 * spacing_m) {
    out.back() = path.back();
  } else if (rest > 0.0) {
    out.push_back(path.back());
  }
  return out;
}

}  // namespace tracetwin::core
