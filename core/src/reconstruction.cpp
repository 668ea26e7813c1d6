#include <cmath>
#include <sstream>

#include <Eigen/QR>

#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

Eigen::Vector3d reconstruct_point(const Points& nb, const Eigen::Vector3d& p, int degree,
                                  double beta) {
  if (nb.size() < static_cast<std::size_t>(degree) + 2) {
    throw StageError("reconstruct", "a neighbourhood of " + std::to_string(nb.size()) +
                                        " points is too small for a degree-" +
                                        std::to_string(degree) + " polynomial");
  }
  const Pca c = pca(nb);
  std::vector<Eigen::Vector2d> q;
  q.reserve(nb.size());
  double scale = 0.0;
  for (const auto& x : nb) {
    const Eigen::Vector3d h = c.axes.transpose() * (x - c.mean);  // eq. 6.9, third part dropped
    q.emplace_back(h.x(), h.y());
    scale = std::max(scale, std::abs(h.x()));
  }
  if (!(scale > 0.0)) return p;
  const Eigen::VectorXd f = fit_polynomial(q, degree, scale);
  const Eigen::Vector3d ph = c.axes.transpose() * (p - c.mean);
  // eq. 6.10: p̃ = μ + Cˣ x̂ + Cʸ f(x̂); β blends from the point itself (0) to p̃ (1).
  const Eigen::Vector3d full =
      c.mean + c.axes.col(0) * ph.x() + c.axes.col(1) * eval_polynomial(f, ph.x(), scale);
  return p + beta * (full - p);
}

namespace {
// Whether x, put at index b of the path, lies ahead of the point before it and behind the one
// after it (each along the path's direction there): the path passes it without turning back.
bool between_neighbours(const Points& path, std::size_t b, const Eigen::Vector3d& x) {
  if (b == 0 || b + 1 >= path.size()) return true;
  const Eigen::Vector3d along = path[b + 1] - path[b - 1];
  return (x - path[b - 1]).dot(along) > 0.0 && (path[b + 1] - x).dot(along) > 0.0;
}
}  // namespace

Points reconstruct_path(const Points& path, const std::vector<Segment>& segments,
                        const ReconstructParams& rp) {
  if (path.empty()) throw StageError("reconstruct", "the path is empty");
  const double length = polyline_length(path);
  if (length < rp.radius_m) {
    std::ostringstream s;
    s << "the path is " << length * 1e3 << " mm long, shorter than the reconstruction radius "
      << rp.radius_m * 1e3 << " mm";
    throw StageError("reconstruct", s.str());
  }
  if (segments.empty()) throw StageError("reconstruct", "no segments to reconstruct");
  Points out = path;
  for (std::size_t si = 0; si < segments.size(); ++si) {
    const Segment& seg = segments[si];
    if (seg.last >= path.size() || seg.first > seg.last) {
      throw StageError("reconstruct",
                       "segment " + std::to_string(si) + " does not index into the path");
    }
    for (std::size_t i = seg.first; i <= seg.last; ++i) {
      Eigen::Vector3d target;
      if (seg.kind == SegmentClass::Straight && rp.lines) {
        target = seg.line.project(path[i]);
      } else if (seg.kind == SegmentClass::CircularArc && rp.circles) {
        target = seg.circle.project(path[i]);
      } else {
        // N_P: the contiguous points of this segment within r of p_i.
        std::size_t lo = i, hi = i;
        while (lo > seg.first && (path[lo - 1] - path[i]).norm() <= rp.radius_m) --lo;
        while (hi < seg.last && (path[hi + 1] - path[i]).norm() <= rp.radius_m) ++hi;
        const Points nb(path.begin() + static_cast<std::ptrdiff_t>(lo),
                        path.begin() + static_cast<std::ptrdiff_t>(hi) + 1);
        target = reconstruct_point(nb, path[i], rp.degree, 1.0);
      }
      out[i] = path[i] + rp.beta * (target - path[i]);
    }
  }
  // A break point belongs to two segments; it took the later one's value above. Put it where
  // both reconstructions meet instead: the corner of two fitted lines, else the mean.
  for (std::size_t si = 0; si + 1 < segments.size(); ++si) {
    const std::size_t b = segments[si].last;
    if (segments[si + 1].first != b) continue;
    const Segment &s0 = segments[si], &s1 = segments[si + 1];
    Eigen::Vector3d corner;
    // Nearly parallel lines (a shallow bend, a user's bump) meet far from the break point, if
    // at all: their corner is used only when it lies within the reconstruction radius, and
    // between its neighbours along the path. Two lines 2° apart and 0.5 mm across meet 14 mm
    // along them: taking that corner would send the path back over itself (a fold the
    // distance to the edge does not show, but the tool turns round on it).
    if (rp.lines && s0.kind == SegmentClass::Straight && s1.kind == SegmentClass::Straight &&
        closest_approach(s0.line, s1.line, corner, 1e-3) &&
        (corner - path[b]).norm() <= rp.radius_m &&
        between_neighbours(out, b, path[b] + rp.beta * (corner - path[b]))) {
      out[b] = path[b] + rp.beta * (corner - path[b]);
      continue;
    }
    auto value_in = [&](const Segment& seg) -> Eigen::Vector3d {
      if (seg.kind == SegmentClass::Straight && rp.lines) return seg.line.project(path[b]);
      if (seg.kind == SegmentClass::CircularArc && rp.circles) return seg.circle.project(path[b]);
      return out[b];
    };
    const Eigen::Vector3d m = 0.5 * (value_in(segments[si]) + value_in(segments[si + 1]));
    out[b] = path[b] + rp.beta * (m - path[b]);
  }
  return out;
}

}  // namespace tracetwin::core
