// Small geometric fits on point sets: PCA (thesis §3.3), 3D line, 3D circle (PCA plane +
// Taubin's algebraic fit, thesis §6.5), and distances to a polyline (thesis §8.1).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace tracetwin::core {

using Points = std::vector<Eigen::Vector3d>;

/// Principal components of a point set. Columns of `axes` are the components, ordered by
/// decreasing variance; `variances` the matching eigenvalues of the covariance (divided by N).
/// axes is a proper rotation (det = +1).
struct Pca {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d variances = Eigen::Vector3d::Zero();
};
/// PCA of points[first, last). Requires at least one point.
Pca pca(const Points& points, std::size_t first, std::size_t last);
inline Pca pca(const Points& points) {
  return pca(points, 0, points.size());
}

struct LineFit {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();       ///< a point on the line (the centroid)
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< unit direction
  double rms_m = 0.0;                                    ///< RMS orthogonal distance
  Eigen::Vector3d project(const Eigen::Vector3d& p) const {
    return point + direction * direction.dot(p - point);
  }
};
/// Least-squares 3D line (first principal component). Requires >= 2 distinct points.
LineFit fit_line(const Points& points, std::size_t first, std::size_t last);
inline LineFit fit_line(const Points& points) {
  return fit_line(points, 0, points.size());
}

/// Where two lines pass closest: the midpoint of their closest points. False (and `out`
/// untouched) when they are parallel within `min_sin2` (sin² of the angle between them).
bool closest_approach(const LineFit& a, const LineFit& b, Eigen::Vector3d& out,
                      double min_sin2 = 1e-6);

struct CircleFit {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit normal of the circle's plane
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();       ///< in-plane axes, u x v = normal
  Eigen::Vector3d v = Eigen::Vector3d::UnitY();
  double radius_m = 0.0;
  double rms_m = 0.0;  ///< RMS 3D distance of the points to the circle
  /// The closest point of the circle to p (its in-plane angle kept, thesis §6.5).
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;
  /// 3D distance from p to the circle.
  double distance(const Eigen::Vector3d& p) const;
};
/// Circle through points[first, last): the plane of the first two principal components, then
/// Taubin's algebraic fit in that plane (solved by Newton's method from 0, the way Chernov's
/// implementation does). Requires >= 3 non-collinear points; collinear input throws
/// std::invalid_argument.
CircleFit fit_circle(const Points& points, std::size_t first, std::size_t last);
inline CircleFit fit_circle(const Points& points) {
  return fit_circle(points, 0, points.size());
}

/// The point of the polyline closest to p, its distance, and its arc length from the start.
struct PolylinePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
  double arc_length_m = 0.0;
};
/// Requires a non-empty polyline.
PolylinePoint closest_on_polyline(const Eigen::Vector3d& p, const Points& polyline);

/// Point-wise orthogonal distance from each point to the polyline `reference` (thesis §8.1).
struct DistanceStats {
  std::vector<double> distances_m;
  double max_m = 0.0;
  double mean_m = 0.0;
  double rms_m = 0.0;
};
DistanceStats distances_to_polyline(const Points& points, const Points& reference);

/// Least-squares polynomial y = Σ c_j (x/scale)^j of the given degree (x scaled for
/// conditioning), and its value at x.
Eigen::VectorXd fit_polynomial(const std::vector<Eigen::Vector2d>& xy, int degree, double scale);
double eval_polynomial(const Eigen::VectorXd& c, double x, double scale);

/// Total length of a polyline.
double polyline_length(const Points& points, std::size_t first, std::size_t last);
/// The arc length along a polyline at each of its points (0 at the first).
std::vector<double> arc_lengths(const Points& points);
/// The chord from the first to the last point within ± half_window_m of arc length of point i
/// (at least its neighbours), `arc` = arc_lengths(points); zero where they coincide.
Eigen::Vector3d chord_direction(const Points& points, const std::vector<double>& arc,
                                std::size_t i, double half_window_m);

/// The median of `values` (for an even count the upper of the two middle values), the scale of
/// the "beyond 3× the median" outlier tests. Throws std::invalid_argument when empty.
double median(std::vector<double> values);
/// A Gaussian's σ over its median absolute deviation: σ ≈ kMadToSigma · MAD.
constexpr double kMadToSigma = 1.4826;
inline double polyline_length(const Points& p) {
  return polyline_length(p, 0, p.size());
}

}  // namespace tracetwin::core
