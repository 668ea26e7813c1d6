#include "tracetwin/core/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace tracetwin::core {

Pca pca(const Points& points, std::size_t first, std::size_t last) {
  if (last <= first || last > points.size()) {
    throw std::invalid_argument("pca: empty or out-of-range point set");
  }
  const double n = static_cast<double>(last - first);
  Pca out;
  for (std::size_t i = first; i < last; ++i) out.mean += points[i];
  out.mean /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = first; i < last; ++i) {
    const Eigen::Vector3d d = points[i] - out.mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  // Eigen sorts ascending; we want descending.
  for (int k = 0; k < 3; ++k) {
    out.axes.col(k) = es.eigenvectors().col(2 - k);
    out.variances[k] = std::max(0.0, es.eigenvalues()[2 - k]);
  }
  if (out.axes.determinant() < 0) out.axes.col(2) = -out.axes.col(2);
  return out;
}

LineFit fit_line(const Points& points, std::size_t first, std::size_t last) {
  if (last < first + 2) throw std::invalid_argument("fit_line: needs at least 2 points");
  const Pca p = pca(points, first, last);
  if (!(p.variances[0] > 0.0)) throw std::invalid_argument("fit_line: all points coincide");
  LineFit f;
  f.point = p.mean;
  f.direction = p.axes.col(0);
  // Orient along the point order.
  if (f.direction.dot(points[last - 1] - points[first]) < 0) f.direction = -f.direction;
  double ss = 0.0;
  for (std::size_t i = first; i < last; ++i) ss += (points[i] - f.project(points[i])).squaredNorm();
  f.rms_m = std::sqrt(ss / static_cast<double>(last - first));
  return f;
}

bool closest_approach(const LineFit& la, const LineFit& lb, Eigen::Vector3d& out, double min_sin2) {
  const Eigen::Vector3d w = la.point - lb.point;
  const double b = la.direction.dot(lb.direction);
  const double den = 1.0 - b * b;
  if (den < min_sin2) return false;
  const double d = la.direction.dot(w), e = lb.direction.dot(w);
  const double s = (b * e - d) / den, t = (e - b * d) / den;
  out = 0.5 * (la.point + s * la.direction + lb.point + t * lb.direction);
  return true;
}

Eigen::Vector3d CircleFit::project(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - center;
  const double x = d.dot(u), y = d.dot(v);
  const double th = std::atan2(y, x);
  return center + radius_m * (std::cos(th) * u + std::sin(th) * v);
}

double CircleFit::distance(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - center;
  const double z = d.dot(normal);
  const double rho = std::hypot(d.dot(u), d.dot(v));
  return std::hypot(rho - radius_m, z);
}

namespace {
// Taubin's algebraic circle fit (Taubin 1991) for 2D points, as Chernov formulates it: the
// moments of the centred data give a cubic characteristic polynomial whose smallest root is
// found by Newton's method from 0. Returns centre (cx, cy) and radius.
Eigen::Vector3d taubin_2d(const std::vector<Eigen::Vector2d>& q) {
  const double n = static_cast<double>(q.size());
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : q) m += p;
  m /= n;
  double Mxx = 0, Myy = 0, Mxy = 0, Mxz = 0, Myz = 0, Mzz = 0;
  for (const auto& p : q) {
    const double x = p.x() - m.x(), y = p.y() - m.y(), z = x * x + y * y;
    Mxx += x * x;
    Myy += y * y;
    Mxy += x * y;
    Mxz += x * z;
    Myz += y * z;
    Mzz += z * z;
  }
  Mxx /= n, Myy /= n, Mxy /= n, Mxz /= n, Myz /= n, Mzz /= n;
  const double Mz = Mxx + Myy;
  const double cov_xy = Mxx * Myy - Mxy * Mxy;
  const double var_z = Mzz - Mz * Mz;
  // Characteristic polynomial P(x) = a3 x^3 + a2 x^2 + a1 x + a0.
  const double a3 = 4.0 * Mz;
  const double a2 = -3.0 * Mz * Mz - Mzz;
  const double a1 = var_z * Mz + 4.0 * cov_xy * Mz - Mxz * Mxz - Myz * Myz;
  const double a0 = Mxz * (Mxz * Myy - Myz * Mxy) + Myz * (Myz * Mxx - Mxz * Mxy) - var_z * cov_xy;
  double x = 0.0, y = a0;
  for (int it = 0; it < 100; ++it) {
    const double dy = a1 + x * (2.0 * a2 + 3.0 * a3 * x);
    const double x_new = x - y / dy;
    if (!std::isfinite(x_new) || x_new == x) break;
    const double y_new = a0 + x_new * (a1 + x_new * (a2 + x_new * a3));
    if (std::abs(y_new) >= std::abs(y)) break;
    x = x_new;
    y = y_new;
  }
  const double det = x * x - x * Mz + cov_xy;
  if (!(std::abs(det) > 0.0) || !std::isfinite(det)) {
    throw std::invalid_argument("fit_circle: points are collinear, no circle fits");
  }
  const double cx = (Mxz * (Myy - x) - Myz * Mxy) / det / 2.0;
  const double cy = (Myz * (Mxx - x) - Mxz * Mxy) / det / 2.0;
  const double r = std::sqrt(cx * cx + cy * cy + Mz);
  if (!std::isfinite(r)) throw std::invalid_argument("fit_circle: no finite circle fits");
  return {cx + m.x(), cy + m.y(), r};
}
}  // namespace

CircleFit fit_circle(const Points& points, std::size_t first, std::size_t last) {
  if (last < first + 3) throw std::invalid_argument("fit_circle: needs at least 3 points");
  const Pca p = pca(points, first, last);
  if (!(p.variances[1] > 1e-18 * std::max(1.0, p.variances[0]))) {
    throw std::invalid_argument("fit_circle: points are collinear, no circle fits");
  }
  CircleFit c;
  c.u = p.axes.col(0);
  c.v = p.axes.col(1);
  c.normal = c.u.cross(c.v);
  std::vector<Eigen::Vector2d> q;
  q.reserve(last - first);
  for (std::size_t i = first; i < last; ++i) {
    const Eigen::Vector3d d = points[i] - p.mean;
    q.emplace_back(d.dot(c.u), d.dot(c.v));
  }
  const Eigen::Vector3d f = taubin_2d(q);
  c.center = p.mean + f.x() * c.u + f.y() * c.v;
  c.radius_m = f.z();
  double ss = 0.0;
  for (std::size_t i = first; i < last; ++i) ss += std::pow(c.distance(points[i]), 2);
  c.rms_m = std::sqrt(ss / static_cast<double>(last - first));
  return c;
}

PolylinePoint closest_on_polyline(const Eigen::Vector3d& p, const Points& poly) {
  if (poly.empty()) throw std::invalid_argument("closest_on_polyline: empty polyline");
  PolylinePoint best{poly.front(), (p - poly.front()).norm(), 0.0};
  double best2 = best.distance_m * best.distance_m, s = 0.0;
  for (std::size_t k = 0; k + 1 < poly.size(); ++k) {
    const Eigen::Vector3d a = poly[k], ab = poly[k + 1] - a;
    const double l2 = ab.squaredNorm(), l = std::sqrt(l2);
    const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d q = a + t * ab;
    const double d2 = (q - p).squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      best.point = q;
      best.arc_length_m = s + t * l;
    }
    s += l;
  }
  best.distance_m = std::sqrt(best2);
  return best;
}

DistanceStats distances_to_polyline(const Points& points, const Points& reference) {
  if (reference.empty()) throw std::invalid_argument("distances_to_polyline: empty reference");
  DistanceStats s;
  s.distances_m.reserve(points.size());
  double sum = 0.0, ss = 0.0;
  for (const auto& p : points) {
    const double best = closest_on_polyline(p, reference).distance_m;
    s.distances_m.push_back(best);
    s.max_m = std::max(s.max_m, best);
    sum += best;
    ss += best * best;
  }
  if (!points.empty()) {
    s.mean_m = sum / static_cast<double>(points.size());
    s.rms_m = std::sqrt(ss / static_cast<double>(points.size()));
  }
  return s;
}

Eigen::VectorXd fit_polynomial(const std::vector<Eigen::Vector2d>& q, int degree, double scale) {
  Eigen::MatrixXd V(static_cast<Eigen::Index>(q.size()), degree + 1);
  Eigen::VectorXd y(static_cast<Eigen::Index>(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i) {
    double xp = 1.0;
    const double x = q[i].x() / scale;
    for (int j = 0; j <= degree; ++j) {
      V(static_cast<Eigen::Index>(i), j) = xp;
      xp *= x;
    }
    y(static_cast<Eigen::Index>(i)) = q[i].y();
  }
  return V.colPivHouseholderQr().solve(y);
}

double eval_polynomial(const Eigen::VectorXd& c, double x, double scale) {
  double y = 0.0;
  for (Eigen::Index j = c.size(); j-- > 0;) y = y * (x / scale) + c(j);
  return y;
}

double median(std::vector<double> v) {
  if (v.empty()) throw std::invalid_argument("median of no values");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

std::vector<double> arc_lengths(const Points& points) {
  std::vector<double> s(points.size(), 0.0);
  for (std::size_t i = 1; i < points.size(); ++i)
    s[i] = s[i - 1] + (points[i] - points[i - 1]).norm();
  return s;
}

Eigen::Vector3d chord_direction(const Points& points, const std::vector<double>& arc,
                                std::size_t i, double half_window_m) {
  std::size_t lo = i, hi = i;
  while (lo > 0 && arc[i] - arc[lo - 1] <= half_window_m) --lo;
  while (hi + 1 < points.size() && arc[hi + 1] - arc[i] <= half_window_m) ++hi;
  const Eigen::Vector3d d = points[std::max(hi, std::min(i + 1, points.size() - 1))] -
                            points[std::min(lo, i == 0 ? 0 : i - 1)];
  return d.norm() < 1e-12 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(d.normalized());
}

double polyline_length(const Points& points, std::size_t first, std::size_t last) {
  double l = 0.0;
  for (std::size_t i = first + 1; i < last; ++i) l += (points[i] - points[i - 1]).norm();
  return l;
}

}  // namespace tracetwin::core
