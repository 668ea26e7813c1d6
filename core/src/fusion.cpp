#include "tracetwin/core/fusion.hpp"

#include <sstream>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "pcl_points.hpp"
#include "point_index.hpp"
#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

using detail::to_pcl;
using detail::to_pcl_point;

namespace {
// PCA frame of a set, the in-plane coordinates of its points, and their polynomial.
struct LocalFit {
  Pca frame;
  Eigen::VectorXd poly;
  double scale = 1.0;
};
LocalFit local_fit(const Points& nb, int degree) {
  LocalFit f;
  f.frame = pca(nb);
  std::vector<Eigen::Vector2d> q;
  double scale = 0.0;
  for (const auto& x : nb) {
    const Vector3d h = f.frame.axes.transpose() * (x - f.frame.mean);
    q.emplace_back(h.x(), h.y());
    scale = std::max(scale, std::abs(h.x()));
  }
  f.scale = scale > 0.0 ? scale : 1.0;
  f.poly = fit_polynomial(q, degree, f.scale);
  return f;
}
}  // namespace

std::vector<Segment> segments_the_scan_confirms(const Points& path,
                                                const std::vector<Segment>& segments,
                                                const Points& edges, double band_m,
                                                double max_rms_m, std::size_t from,
                                                std::size_t to) {
  std::vector<Segment> out = segments;
  if (edges.empty()) return out;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(edges));
  std::vector<int> idx;
  std::vector<float> d2;
  for (std::size_t j = 0; j < out.size(); ++j) {
    Segment& seg = out[j];
    if (seg.kind == SegmentClass::Curved || seg.last >= path.size() || seg.first >= seg.last)
      continue;
    // Not within two bands of a break point shared with the next (previous) segment: there
    // that segment's edge (a corner's other leg) lies within the band too. At the path's own
    // ends nothing else meets the edge, and there a line taken for a gentle curve is farthest
    // from it: the edge points are kept up to the end, as long as they lie within the span of
    // the segment's chord (beyond it the part may turn).
    const bool break_before = j > 0 && out[j - 1].last == seg.first;
    const bool break_after = j + 1 < out.size() && out[j + 1].first == seg.last;
    const std::size_t lo = std::max(seg.first, from), hi = std::min(seg.last, to - 1);
    if (to == 0 || lo >= hi) continue;
    const Vector3d a = path[lo], chord = path[hi] - a;
    const double span = chord.norm();
    if (!(span > 0.0)) continue;
    const Vector3d dir = chord / span;
    std::vector<std::uint8_t> taken(edges.size(), 0);
    Points near;
    for (std::size_t i = lo; i <= hi; ++i) {
      if ((break_before && (path[i] - path[seg.first]).norm() < 2.0 * band_m) ||
          (break_after && (path[i] - path[seg.last]).norm() < 2.0 * band_m))
        continue;
      tree.radiusSearch(to_pcl_point(path[i]), band_m, idx, d2);
      for (int k : idx) {
        const Vector3d& e = edges[static_cast<std::size_t>(k)];
        const double s = dir.dot(e - a);
        if (taken[static_cast<std::size_t>(k)] || s < 0.0 || s > span) continue;
        taken[static_cast<std::size_t>(k)] = 1;
        near.push_back(e);
      }
    }
    seg.scan_points = near.size();
    if (near.size() < 10) continue;
    double rms = 0.0;
    std::function<Vector3d(const Vector3d&)> project;
    if (seg.kind == SegmentClass::Straight) {
      const LineFit f = fit_line(near);
      rms = f.rms_m;
      project = [f](const Vector3d& x) { return f.project(x); };
    } else {
      try {
        const CircleFit f = fit_circle(near);
        rms = f.rms_m;
        project = [f](const Vector3d& x) { return f.project(x); };
      } catch (const std::exception&) {
        rms = std::numeric_limits<double>::infinity();  // the edge points are collinear
      }
    }
    seg.scan_rms_m = rms;
    if (project) {
      const double bin = 10e-3;
      const std::size_t n = static_cast<std::size_t>(span / bin) + 1;
      std::vector<Vector3d> sum(n, Vector3d::Zero());
      std::vector<int> count(n, 0);
      for (const auto& e : near) {
        const std::size_t b = std::min(n - 1, static_cast<std::size_t>(dir.dot(e - a) / bin));
        sum[b] += e - project(e);
        ++count[b];
      }
      seg.scan_offset_m = 0.0;
      for (std::size_t b = 0; b < n; ++b)
        if (count[b] >= 5)
          seg.scan_offset_m = std::max(seg.scan_offset_m, sum[b].norm() / count[b]);
    }
    if (rms > max_rms_m) seg.kind = SegmentClass::Curved;
  }
  return out;
}

double share_over_face(const Points& path, const Points& surface, double radius_m) {
  if (path.size() < 2) throw StageError("registration", "the path has fewer than 2 points");
  if (surface.empty()) return 0.0;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(surface));
  std::vector<int> idx;
  std::vector<float> d2;
  std::size_t over = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vector3d t =
        (path[std::min(i + 1, path.size() - 1)] - path[i > 0 ? i - 1 : 0]).normalized();
    if (tree.radiusSearch(to_pcl_point(path[i]), radius_m, idx, d2) < 10) continue;
    Points ns;
    for (int k : idx) ns.push_back(surface[static_cast<std::size_t>(k)]);
    const Pca sp = pca(ns);
    if (sp.variances.z() >= 0.05 * sp.variances.y()) continue;
    const Vector3d across = sp.axes.col(2).cross(t).normalized();
    int left = 0, right = 0;
    for (const auto& x : ns) {
      const double a = across.dot(x - path[i]);
      left += a > 0.5 * radius_m;
      right += a < -0.5 * radius_m;
    }
    over += left >= 3 && right >= 3;
  }
  return static_cast<double>(over) / static_cast<double>(path.size());
}

EdgeCoverage edge_coverage(const Points& path, const Points& edges, double radius_m) {
  EdgeCoverage c;
  if (path.empty()) return c;
  const std::vector<double> arc = arc_lengths(path);
  std::vector<bool> near(path.size(), false);
  if (!edges.empty()) {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(to_pcl(edges));
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (std::size_t i = 0; i < path.size(); ++i)
      near[i] = tree.nearestKSearch(to_pcl_point(path[i]), 1, idx, d2) == 1 &&
                d2[0] <= radius_m * radius_m;
  }
  std::size_t count = 0;
  for (std::size_t i = 0, run = 0; i < path.size(); ++i) {
    count += near[i];
    if (near[i]) continue;
    if (i == 0 || near[i - 1]) {
      run = i;
      c.gaps.emplace_back(arc[i], arc[i]);
    }
    c.gaps.back().second = arc[i];
    if (arc[i] - arc[run] >= c.gap_to_m - c.gap_from_m)
      c.gap_from_m = arc[run], c.gap_to_m = arc[i];
  }
  c.share = static_cast<double>(count) / static_cast<double>(path.size());
  return c;
}

namespace {
// α at each path point with a scanned target: the RMS of the distances across to their targets
// (`across`, negative where a point has none) over the contiguous path points within r; beyond
// hand_error the path is that much less sure, and α falls with the square of the ratio.
std::vector<double> local_alphas(const Points& path, const std::vector<double>& across,
                                 const SurfaceReconstructParams& p) {
  std::vector<double> a(path.size(), p.alpha);
  if (!(p.hand_error_m > 0.0)) return a;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (across[i] < 0.0) continue;
    double ss = 0.0;
    int n = 0;
    for (std::size_t j = i + 1; j-- > 0 && (path[j] - path[i]).norm() <= p.radius_m;)
      if (across[j] >= 0.0) ss += across[j] * across[j], ++n;
    for (std::size_t j = i + 1; j < path.size() && (path[j] - path[i]).norm() <= p.radius_m; ++j)
      if (across[j] >= 0.0) ss += across[j] * across[j], ++n;
    const double rms = std::sqrt(ss / std::max(n, 1));
    if (rms > p.hand_error_m) a[i] = p.alpha * (p.hand_error_m / rms) * (p.hand_error_m / rms);
  }
  return a;
}
}  // namespace

namespace {
// f_S holds where its points are: a path point beyond the extent [lo, hi] of N_S along x̂_S (the
// end of a scanned stretch of edge, the points within r all on one side) would take a
// polynomial extrapolated over up to r. The surface's share fades to 0 beyond that extent, over
// a quarter of the extent (at most r/4): a short set's polynomial holds for less (a quadratic
// through a dozen points spanning 2 mm, evaluated 18 mm away, can be centimetres off).
double surface_share(double lo, double hi, double x, const SurfaceReconstructParams& p) {
  const double outside = std::max({0.0, lo - x, x - hi});
  const double fade = 0.25 * std::min(p.radius_m, hi - lo) + 1e-12;
  return (1.0 - p.alpha) * std::clamp(1.0 - outside / fade, 0.0, 1.0);
}

struct FacePoint {
  std::size_t i;
  Vector3d foot, n;  // the smoothed path point's foot on the face's plane, its normal
  double h;          // its height above the plane
};

struct EdgePoint {
  std::size_t i;
  Vector3d full, across;  // the smoothed path point; its way across to the edge curve
  double share;           // the surface's share at the fixed α, faded past the edge's extent
};

// Over a face (no edge near): the surface's structure is its height along its normal. Where
// the nearest surface points `ns` lie in a plane, the smoothed path point `full` keeps the α
// share of its height above it (eq. 6.13 with C_P^y the surface normal: on a flat face f_S is
// the plane), set once every face point's height is known (settle_face_heights). None when
// the points are not planar.
std::optional<FacePoint> face_point(std::size_t i, const Points& ns, const Vector3d& full) {
  const Pca sp = pca(ns);
  if (!(sp.variances.z() < 0.05 * sp.variances.y())) return std::nullopt;
  const Vector3d n = sp.axes.col(2);
  return FacePoint{i, full - n.dot(full - sp.mean) * n, n, n.dot(full - sp.mean)};
}

// Along an edge the across-path error has two directions: C_P^y (eq. 6.13) and C_P^z, out of
// the path's plane, which eq. 6.13 leaves alone. The edge points `ns` within r are a curve: in
// their PCA frame both across coordinates are polynomials of the first, g_y(x̂_S) and g_z(x̂_S);
// the smoothed path point `full` moves the (1 − α) share of the way to that curve across it
// (its tangent there is dropped: no slide along the path). A nearly straight set has no
// distinct second axis: the pair of polynomials describes it whichever way its frame turns
// about the first. The share is set once every edge point's distance across is known.
EdgePoint edge_point(std::size_t i, const Points& ns, const Vector3d& full,
                     const SurfaceReconstructParams& p) {
  const Pca sf = pca(ns);
  std::vector<Eigen::Vector2d> qy, qz;
  double scale = 0.0, lo_s = std::numeric_limits<double>::infinity(), hi_s = -lo_s;
  for (const auto& x : ns) {
    const Vector3d u = sf.axes.transpose() * (x - sf.mean);
    qy.emplace_back(u.x(), u.y());
    qz.emplace_back(u.x(), u.z());
    scale = std::max(scale, std::abs(u.x()));
    lo_s = std::min(lo_s, u.x()), hi_s = std::max(hi_s, u.x());
  }
  scale = scale > 0.0 ? scale : 1.0;
  const Eigen::VectorXd gy = fit_polynomial(qy, p.degree, scale);
  const Eigen::VectorXd gz = fit_polynomial(qz, p.degree, scale);
  const double xs = sf.axes.col(0).dot(full - sf.mean);
  const Vector3d c = sf.mean + sf.axes.col(0) * xs +
                     sf.axes.col(1) * eval_polynomial(gy, xs, scale) +
                     sf.axes.col(2) * eval_polynomial(gz, xs, scale);
  // The curve's tangent at xs, from the polynomials' slopes.
  auto slope = [&](const Eigen::VectorXd& g) {
    double d = 0.0, xp = 1.0;
    for (Eigen::Index j = 1; j < g.size(); ++j) {
      d += static_cast<double>(j) * g(j) * xp;
      xp *= xs / scale;
    }
    return d / scale;
  };
  const Vector3d t =
      (sf.axes.col(0) + sf.axes.col(1) * slope(gy) + sf.axes.col(2) * slope(gz)).normalized();
  const Vector3d d = c - full;
  return {i, full, d - d.dot(t) * t, surface_share(lo_s, hi_s, xs, p)};
}

// The path's across coordinate y at x (the path's own polynomial) blended with the surface
// points' polynomial f_S (eq. 6.13): the surface's share, faded past the points' extent.
double blend_with_surface(const Points& ns, const LocalFit& fp, const Vector3d& x, double y,
                          const SurfaceReconstructParams& p) {
  const LocalFit fs = local_fit(ns, p.degree);
  // Orient the surface frame's first axis like the path's, so x̂_S runs the same way.
  Eigen::Matrix3d A = fs.frame.axes;
  if (A.col(0).dot(fp.frame.axes.col(0)) < 0) A.col(0) = -A.col(0), A.col(1) = -A.col(1);
  const double xs = A.col(0).dot(x - fs.frame.mean);
  const double sign = A.col(1).dot(fp.frame.axes.col(1)) < 0 ? -1.0 : 1.0;
  Eigen::VectorXd coeff = fs.poly;
  if (A.col(0).dot(fs.frame.axes.col(0)) < 0) {  // x flipped: f(−x), and y flipped with it
    for (Eigen::Index j = 1; j < coeff.size(); j += 2) coeff(j) = -coeff(j);
    coeff = -coeff;
  }
  const double ys = sign * eval_polynomial(coeff, xs, fs.scale);
  double lo_s = std::numeric_limits<double>::infinity(), hi_s = -lo_s;
  for (const auto& q : ns) {
    const double u = A.col(0).dot(q - fs.frame.mean);
    lo_s = std::min(lo_s, u), hi_s = std::max(hi_s, u);
  }
  const double share = surface_share(lo_s, hi_s, xs, p);
  return (1.0 - share) * y + share * ys;
}

// A contact path's height above a face is the hand's and the tracker's noise: its spread,
// measured robustly over the path's face points (kMadToSigma × the median |h|), bounds the
// height the α share keeps. A pen lifted or pressed beyond face_noise_sigmas of it (a user's
// bump, paper §V) is not noise: only the bound is kept, the rest goes back onto the surface.
void settle_face_heights(const std::vector<FacePoint>& faces, const Points& path,
                         const SurfaceReconstructParams& p, Points& out) {
  if (faces.empty()) return;
  std::vector<double> a;
  for (const FacePoint& f : faces) a.push_back(std::abs(f.h));
  const double cap = p.face_noise_sigmas * kMadToSigma * median(a);
  for (const FacePoint& f : faces) {
    const Vector3d fused = f.foot + p.alpha * std::clamp(f.h, -cap, cap) * f.n;
    out[f.i] = path[f.i] + p.beta * (fused - path[f.i]);
  }
}
}  // namespace

Points reconstruct_with_surface(const Points& path, const Points& edge, const Points& surface,
                                const SurfaceReconstructParams& p) {
  if (path.size() < 3) throw StageError("reconstruct", "the path has fewer than 3 points");
  if (polyline_length(path) < p.radius_m) {
    throw StageError("reconstruct", "the path is shorter than the reconstruction radius");
  }
  if (edge.empty() && surface.empty()) throw StageError("reconstruct", "no surface points");
  pcl::KdTreeFLANN<pcl::PointXYZ> et, st;
  if (!edge.empty()) et.setInputCloud(to_pcl(edge));
  if (!surface.empty()) st.setInputCloud(to_pcl(surface));
  Points out = path;
  std::vector<int> idx;
  std::vector<float> d2;
  const auto need = static_cast<std::size_t>(p.degree) + 2;
  // A path point with edge points within 2r but too few within r lies along an edge whose
  // scan has a gap there: its nearest surface points are the two faces' round-off along the
  // edge, no face to project onto (a path across a face's rounded rim there would be pulled
  // millimetres off). It keeps the path's own polynomial.
  auto edge_beside = [&](const Vector3d& x) {
    return !edge.empty() && et.nearestKSearch(to_pcl_point(x), 1, idx, d2) == 1 &&
           d2[0] <= 4.0 * p.radius_m * p.radius_m;
  };
  std::vector<FacePoint> faces;
  std::vector<EdgePoint> edge_points;
  std::vector<double> across_m(path.size(), -1.0);
  for (std::size_t i = 0; i < path.size(); ++i) {
    std::size_t lo = i, hi = i;
    while (lo > 0 && (path[lo - 1] - path[i]).norm() <= p.radius_m) --lo;
    while (hi + 1 < path.size() && (path[hi + 1] - path[i]).norm() <= p.radius_m) ++hi;
    const Points np(path.begin() + static_cast<std::ptrdiff_t>(lo),
                    path.begin() + static_cast<std::ptrdiff_t>(hi) + 1);
    if (np.size() < need) {
      throw StageError("reconstruct", "a neighbourhood of " + std::to_string(np.size()) +
                                          " path points is too small for the polynomial");
    }
    Points ns;
    bool near_edge = false;
    if (!edge.empty() &&
        et.radiusSearch(to_pcl_point(path[i]), p.radius_m, idx, d2) >= static_cast<int>(need)) {
      for (int k : idx) ns.push_back(edge[static_cast<std::size_t>(k)]);
      near_edge = true;
    } else if (!surface.empty() && !edge_beside(path[i])) {
      st.nearestKSearch(to_pcl_point(path[i]), p.surface_k, idx, d2);
      for (int k : idx) ns.push_back(surface[static_cast<std::size_t>(k)]);
    }
    const LocalFit fp = local_fit(np, p.degree);
    const Vector3d h = fp.frame.axes.transpose() * (path[i] - fp.frame.mean);
    double y = eval_polynomial(fp.poly, h.x(), fp.scale);
    const bool fuse = ns.size() >= need && p.alpha < 1.0;
    auto smoothed = [&] {
      return Vector3d(fp.frame.mean + fp.frame.axes.col(0) * h.x() + fp.frame.axes.col(1) * y);
    };
    if (fuse && !near_edge)
      if (const auto f = face_point(i, ns, smoothed())) {
        faces.push_back(*f);
        continue;
      }
    if (fuse && near_edge && p.edge_3d) {
      edge_points.push_back(edge_point(i, ns, smoothed(), p));
      across_m[i] = edge_points.back().across.norm();
      continue;
    }
    if (fuse) y = blend_with_surface(ns, fp, path[i], y, p);
    out[i] = path[i] + p.beta * (smoothed() - path[i]);
  }
  const std::vector<double> alpha = local_alphas(path, across_m, p);
  for (const EdgePoint& e : edge_points) {
    const double fade = p.alpha < 1.0 ? e.share / (1.0 - p.alpha) : 0.0;
    out[e.i] = path[e.i] + p.beta * (e.full + (1.0 - alpha[e.i]) * fade * e.across - path[e.i]);
  }
  settle_face_heights(faces, path, p, out);
  return out;
}

namespace {
// Edge points along a segment: near it and not beyond its ends; the stretch they cover.
struct Along {
  Points near;
  double from = 0.0, to = 0.0;
};
Along edge_points_along(const Points& sp, const Points& edge, double band_m) {
  Along a;
  const double length = polyline_length(sp);
  a.from = length;
  for (const auto& e : edge) {
    const PolylinePoint c = closest_on_polyline(e, sp);
    if (c.distance_m <= band_m && c.arc_length_m > 1e-3 && c.arc_length_m < length - 1e-3) {
      a.near.push_back(e);
      a.from = std::min(a.from, c.arc_length_m);
      a.to = std::max(a.to, c.arc_length_m);
    }
  }
  return a;
}

// The points within 3× the median residual of a fit.
template <class Fit>
Points within_three_medians(const Fit& fit, const Points& near) {
  std::vector<double> r;
  for (const auto& x : near) r.push_back((fit.project(x) - x).norm());
  const double lim = 3.0 * median(r);
  Points keep;
  for (std::size_t k = 0; k < near.size(); ++k)
    if (r[k] <= lim) keep.push_back(near[k]);
  return keep;
}

// A straight segment's line through its edge points (refitted without the points beyond 3×
// the median residual), directed from the segment's first point to its last; none where fewer
// than 10 edge points are near or the line is more than 10° off the path's.
std::optional<LineFit> segment_line(const Points& sp, const Along& al) {
  if (al.near.size() < 10) return std::nullopt;
  LineFit f = fit_line(al.near);
  const Points keep = within_three_medians(f, al.near);
  if (keep.size() >= 10) f = fit_line(keep);
  const LineFit fp = fit_line(sp);
  if (std::abs(f.direction.dot(fp.direction)) < std::cos(10.0 * M_PI / 180.0)) return std::nullopt;
  if (f.direction.dot(sp.back() - sp.front()) < 0) f.direction = -f.direction;
  return f;
}

// Where two fitted lines meet at a shared break point, their corner: the midpoint of their
// closest approach (none for lines within 10° of parallel).
std::optional<Vector3d> corner(const LineFit& a, const LineFit& b) {
  const double sin10 = std::sin(10.0 * M_PI / 180.0);
  Vector3d c;
  if (!closest_approach(a, b, c, sin10 * sin10)) return std::nullopt;
  return c;
}

// The segment's points projected on its line. A line ends at its corner with the next
// (previous) fitted line: a path point projected past it (the hand overshoots a corner, and
// the break point may fall a point late) belongs on the other leg, or on the corner itself.
std::vector<Vector3d> line_targets(const Points& sp, const LineFit& f, const LineFit* prev,
                                   const LineFit* next) {
  const std::optional<Vector3d> c_next = next ? corner(f, *next) : std::nullopt;
  const std::optional<Vector3d> c_prev = prev ? corner(*prev, f) : std::nullopt;
  std::vector<Vector3d> target(sp.size());
  for (std::size_t k = 0; k < sp.size(); ++k) {
    Vector3d t = f.project(sp[k]);
    if (c_next && (t - *c_next).dot(f.direction) > 0.0) {
      const Vector3d o = next->project(sp[k]);
      t = (o - *c_next).dot(next->direction) >= 0.0 ? o : *c_next;
    }
    if (c_prev && (t - *c_prev).dot(f.direction) < 0.0) {
      const Vector3d o = prev->project(sp[k]);
      t = (o - *c_prev).dot(prev->direction) <= 0.0 ? o : *c_prev;
    }
    target[k] = t;
  }
  return target;
}

// An arc segment's points projected on the circle through its edge points (refitted without
// the points beyond 3× the median residual); none where fewer than 10 are near, the points are
// collinear or the radius is more than 20 % off the path's own circle.
std::optional<std::vector<Vector3d>> arc_targets(const Points& sp, const Along& al) {
  if (al.near.size() < 10) return std::nullopt;
  CircleFit f, fp;
  try {
    f = fit_circle(al.near);
    const Points keep = within_three_medians(f, al.near);
    if (keep.size() >= 10) f = fit_circle(keep);
    fp = fit_circle(sp);
  } catch (const std::invalid_argument&) {
    return std::nullopt;  // collinear: no circle to fit
  }
  if (std::abs(f.radius_m - fp.radius_m) > 0.2 * fp.radius_m) return std::nullopt;
  std::vector<Vector3d> target(sp.size());
  for (std::size_t k = 0; k < sp.size(); ++k) target[k] = f.project(sp[k]);
  return target;
}
}  // namespace

Points fuse_segments_with_edges(const Points& path, const std::vector<Segment>& segments,
                                const Points& edge, const Points& local,
                                const SurfaceReconstructParams& p, int* fitted) {
  if (local.size() != path.size())
    throw StageError("reconstruct", "the local reconstruction does not match the path");
  Points out = local;
  if (fitted) *fitted = 0;
  std::vector<int> owners(path.size(), 0);
  std::vector<Vector3d> sum(path.size(), Vector3d::Zero());
  for (const Segment& seg : segments)
    if (seg.last >= path.size() || seg.first >= seg.last)
      throw StageError("reconstruct", "a segment does not index into the path");
  auto points_of = [&](const Segment& seg) {
    return Points(path.begin() + static_cast<std::ptrdiff_t>(seg.first),
                  path.begin() + static_cast<std::ptrdiff_t>(seg.last) + 1);
  };
  std::vector<std::optional<LineFit>> lines(segments.size());
  std::vector<Along> alongs(segments.size());
  for (std::size_t j = 0; j < segments.size(); ++j) {
    const Segment& seg = segments[j];
    if (seg.kind != SegmentClass::Straight && seg.kind != SegmentClass::CircularArc) continue;
    const Points sp = points_of(seg);
    if (sp.size() < 3) continue;
    alongs[j] = edge_points_along(sp, edge, p.segment_band_m);
    if (seg.kind == SegmentClass::Straight) lines[j] = segment_line(sp, alongs[j]);
  }
  for (std::size_t j = 0; j < segments.size(); ++j) {
    const Segment& seg = segments[j];
    const bool line = seg.kind == SegmentClass::Straight;
    if (!line && seg.kind != SegmentClass::CircularArc) continue;
    const Points sp = points_of(seg);
    if (sp.size() < 3) continue;
    const Along& al = alongs[j];
    std::vector<Vector3d> target;
    if (line) {
      if (!lines[j]) continue;
      const bool joins_next =
          j + 1 < segments.size() && lines[j + 1] && segments[j + 1].first == seg.last;
      const bool joins_prev = j > 0 && lines[j - 1] && segments[j - 1].last == seg.first;
      target = line_targets(sp, *lines[j], joins_prev ? &*lines[j - 1] : nullptr,
                            joins_next ? &*lines[j + 1] : nullptr);
    } else if (auto t = arc_targets(sp, al)) {
      target = std::move(*t);
    } else {
      continue;
    }
    if (fitted) ++*fitted;
    // A circle holds where its edge points are: fitted to part of an arc its centre and radius
    // are loosely set, and beyond the stretch the points cover it is not extrapolated (over an
    // unseen stretch of rim it runs millimetres off within a few centimetres); over the radius
    // r beyond that stretch the point blends from the fit to the registered path (the local
    // result there, no edge point near, is fitted to surface points alone). A line
    // extrapolates well: corner points stop a few millimetres short of a part's corner (the
    // cloud's smoothing rounds it), and the line is still right there.
    std::vector<double> across(sp.size());
    for (std::size_t k = 0; k < sp.size(); ++k) across[k] = (target[k] - sp[k]).norm();
    const std::vector<double> alpha = local_alphas(sp, across, p);
    double s_k = 0.0;
    for (std::size_t k = 0; k < sp.size(); ++k) {
      if (k > 0) s_k += (sp[k] - sp[k - 1]).norm();
      const double beyond = line ? 0.0 : std::max({0.0, al.from - s_k, s_k - al.to});
      const double w = std::clamp(1.0 - beyond / std::max(p.radius_m, 1e-9), 0.0, 1.0);
      const std::size_t i = seg.first + k;
      const Vector3d fused = alpha[k] * sp[k] + (1.0 - alpha[k]) * target[k];
      const Vector3d fitted_i = path[i] + p.beta * (fused - path[i]);
      sum[i] += w * fitted_i + (1.0 - w) * path[i];
      ++owners[i];
    }
  }
  for (std::size_t i = 0; i < path.size(); ++i)
    if (owners[i] > 0) out[i] = sum[i] / owners[i];
  return out;
}

}  // namespace tracetwin::core
