#include "tracetwin/core/registration.hpp"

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
#include "tracetwin/hal/rigid_fit.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {
using detail::to_pcl;
pcl::PointXYZ pt(const Vector3d& x) {
  return detail::to_pcl_point(x);
}
bool tree_nearest(pcl::KdTreeFLANN<pcl::PointXYZ>& tree, const Vector3d& y, std::vector<int>& idx,
                  std::vector<float>& d2) {
  return tree.nearestKSearch(pt(y), 1, idx, d2) == 1;
}

// ICP from one start; returns the final transform and RMS. Pairs beyond 3× the median pair
// distance (another edge near a corner, an outlier) are left out of each step.
std::pair<Isometry3d, double> icp(const Points& path, const Points& edge,
                                  const detail::PointIndex& tree, Isometry3d T,
                                  const RegistrationParams& p, bool rotate) {
  std::vector<int> idx;
  std::vector<float> d2;
  double rms = std::numeric_limits<double>::infinity();
  const double max2 = p.max_pair_distance_m * p.max_pair_distance_m;
  std::vector<double> dist;
  Points moved(path.size());
  for (int it = 0; it < p.max_iterations; ++it) {
    Points from, to;
    dist.clear();
    for (std::size_t i = 0; i < path.size(); ++i) moved[i] = T * path[i];
    tree.knn(moved, 1, idx, d2, 1);
    for (std::size_t i = 0; i < path.size(); ++i) {
      const Vector3d& y = moved[i];
      if (idx[i] < 0 || d2[i] > max2) continue;
      const Vector3d& target = edge[static_cast<std::size_t>(idx[i])];
      from.push_back(y);
      to.push_back(target);
      dist.push_back((target - y).norm());
    }
    if (from.size() < 3) return {T, std::numeric_limits<double>::infinity()};
    const double lim = std::max(3.0 * median(dist), 1e-4);
    Points f2, t2;
    double ss = 0.0;
    for (std::size_t k = 0; k < from.size(); ++k)
      if (dist[k] <= lim) f2.push_back(from[k]), t2.push_back(to[k]), ss += dist[k] * dist[k];
    if (f2.size() < 3) return {T, std::numeric_limits<double>::infinity()};
    const double now = std::sqrt(ss / static_cast<double>(f2.size()));
    if (rotate) {
      T = hal::rigid_fit(f2, t2) * T;
    } else {
      Vector3d shift = Vector3d::Zero();
      for (std::size_t k = 0; k < f2.size(); ++k) shift += t2[k] - f2[k];
      T = Eigen::Translation3d(shift / static_cast<double>(f2.size())) * T;
    }
    if (std::abs(rms - now) < p.convergence_m) {
      rms = now;
      break;
    }
    rms = now;
  }
  return {T, rms};
}
}  // namespace

namespace {
// Identity and ± angle about the path's three principal axes through its centroid.
std::vector<Isometry3d> start_transforms(const Points& path, double angle) {
  const Pca c = pca(path);
  std::vector<Isometry3d> starts{Isometry3d::Identity()};
  for (int a = 0; a < 3; ++a)
    for (double s : {-1.0, 1.0}) {
      Isometry3d T = Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(s * angle, c.axes.col(a)).toRotationMatrix();
      T.translation() = c.mean - T.linear() * c.mean;  // about the path's centroid
      starts.push_back(T);
    }
  return starts;
}
void check_sets(const Points& path, const Points& edge) {
  if (path.size() < 3) throw StageError("registration", "the path has fewer than 3 points");
  if (edge.size() < 3) {
    throw StageError("registration",
                     "the scan has fewer than 3 edge points to register the path to");
  }
}
}  // namespace

PathRegistration register_path(const Points& path, const Points& edge,
                               const RegistrationParams& p) {
  return register_path(path, edge, p, Isometry3d::Identity());
}

PathRegistration register_path(const Points& path, const Points& edge, const RegistrationParams& p,
                               const Isometry3d& initial) {
  check_sets(path, edge);
  const detail::PointIndex tree(edge);
  Points moved;
  for (const auto& x : path) moved.push_back(initial * x);
  PathRegistration out;
  const auto [Tt, rms_t] = icp(path, edge, tree, initial, p, false);
  out.translation_rms_m = rms_t;
  out.rms_m = rms_t;
  out.T = Tt;
  out.starts = 1;
  if (p.rotation_gain > 0.0) {
    const std::vector<Isometry3d> starts = p.turned_starts
                                               ? start_transforms(moved, p.initial_angle_rad)
                                               : std::vector<Isometry3d>{Isometry3d::Identity()};
    out.starts += static_cast<int>(starts.size());
    double best = std::numeric_limits<double>::infinity();
    Isometry3d Tr = Isometry3d::Identity();
    int best_k = 0;
    for (std::size_t k = 0; k < starts.size(); ++k) {
      const auto [T, rms] = icp(path, edge, tree, starts[k] * initial, p, true);
      if (rms < best) best = rms, Tr = T, best_k = static_cast<int>(k) + 1;
    }
    const double turn = Eigen::AngleAxisd(Tr.linear() * initial.linear().transpose()).angle();
    if (std::isfinite(best) && (!std::isfinite(rms_t) || best < p.rotation_gain * rms_t) &&
        (turn <= p.max_turn_rad || !std::isfinite(rms_t))) {
      out.rms_m = best;
      out.T = Tr;
      out.best_start = best_k;
      out.turned = true;
    }
  }
  if (!std::isfinite(out.rms_m)) {
    throw StageError("registration", "no start brought the path within " +
                                         std::to_string(p.max_pair_distance_m * 1e3) +
                                         " mm of the edge points");
  }
  return out;
}

RegistrationVerdict judge_registration(const PathRegistration& r, const Points& path,
                                       const RegistrationParams& p) {
  RegistrationVerdict v;
  for (const auto& x : path) v.max_move_m = std::max(v.max_move_m, (r.T * x - x).norm());
  std::ostringstream m;
  m.precision(3);
  if (!(r.rms_m <= p.accept_rms_m)) {
    m << "its RMS " << r.rms_m * 1e3 << " mm is above accept_rms_mm " << p.accept_rms_m * 1e3
      << " mm: the scan does not confirm the path";
  } else if (!(v.max_move_m <= p.max_move_m)) {
    m << "it would move the path by up to " << v.max_move_m * 1e3 << " mm (turn "
      << Eigen::AngleAxisd(r.T.linear()).angle() * 180.0 / M_PI << "°), more than the "
      << p.max_move_m * 1e3 << " mm the calibrations can be off (max_move_mm): a wrong match";
  } else {
    v.accepted = true;
    if (v.max_move_m > p.suspect_move_m) {
      std::ostringstream w;
      w.precision(3);
      w << "the scan and the demonstrated path disagree by up to " << v.max_move_m * 1e3
        << " mm, more than " << p.suspect_move_m * 1e3
        << " mm (suspect_move_mm) that calibrated pen and scanner allow: the scanner's mount "
           "(hand-eye) or the pen's tip calibration is suspect";
      v.suspect = w.str();
    }
  }
  v.reason = m.str();
  return v;
}

std::vector<Vector3d> path_directions(const Points& path, double half_window_m) {
  if (path.size() < 2) throw StageError("registration", "the path has fewer than 2 points");
  const std::vector<double> s = arc_lengths(path);
  std::vector<Vector3d> out;
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    while (s[i] - s[lo] > half_window_m) ++lo;
    while (hi + 1 < path.size() && s[hi + 1] - s[i] <= half_window_m) ++hi;
    std::size_t a = lo, b = hi;
    if (a == b) a = i == 0 ? 0 : i - 1, b = std::min(path.size() - 1, i + 1);
    const Vector3d d = path[b] - path[a];
    if (d.norm() < 1e-12) {
      throw StageError("registration", "path points around " + std::to_string(i) + " coincide");
    }
    out.push_back(d.normalized());
  }
  return out;
}

namespace {
// Rotation-only ICP on the unit sphere: R·t_i ≈ ± d_j, d_j the closest direction (either sign)
// among the edge points near path point i (directions only from the part of the surface the
// path follows, §6.4 — on a circle's rim every direction occurs somewhere).
std::pair<Matrix3d, double> sphere_icp(const Points& t, const std::vector<Vector3d>& dirs,
                                       const std::vector<std::vector<int>>& cand, Matrix3d R,
                                       int iterations) {
  double rms = std::numeric_limits<double>::infinity();
  for (int it = 0; it < iterations; ++it) {
    Matrix3d H = Matrix3d::Zero();
    double ss = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (cand[i].empty()) continue;
      const Vector3d y = R * t[i];
      double best = -1.0;
      Vector3d s = Vector3d::Zero();
      for (int j : cand[i]) {
        const double c = y.dot(dirs[static_cast<std::size_t>(j)]);
        if (std::abs(c) > best)
          best = std::abs(c),
          s = c < 0 ? -dirs[static_cast<std::size_t>(j)] : dirs[static_cast<std::size_t>(j)];
      }
      H += y * s.transpose();
      ss += (y - s).squaredNorm();
      ++n;
    }
    if (n < 3) return {R, std::numeric_limits<double>::infinity()};
    const double now = std::sqrt(ss / n);
    Eigen::JacobiSVD<Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Matrix3d D = Matrix3d::Identity();
    D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    R = svd.matrixV() * D * svd.matrixU().transpose() * R;
    if (std::abs(rms - now) < 1e-10) {
      rms = now;
      break;
    }
    rms = now;
  }
  return {R, rms};
}
// Statistical outlier removal on the sphere (thesis §6.4): a point whose distance to its n-th
// nearest neighbour is beyond mean + c·σ of all such distances is an outlier. 1 = inlier.
std::vector<std::uint8_t> sphere_inliers(const Points& d, int n, double c) {
  std::vector<std::uint8_t> keep(d.size(), 1);
  if (d.size() <= static_cast<std::size_t>(n) + 1) return keep;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(d));
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<double> dn(d.size());
  double mean = 0.0, sq = 0.0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    tree.nearestKSearch(pt(d[i]), n + 1, idx, d2);  // the point itself first
    dn[i] = std::sqrt(static_cast<double>(d2.back()));
    mean += dn[i];
    sq += dn[i] * dn[i];
  }
  mean /= static_cast<double>(d.size());
  const double sd = std::sqrt(std::max(0.0, sq / static_cast<double>(d.size()) - mean * mean));
  for (std::size_t i = 0; i < d.size(); ++i) keep[i] = dn[i] <= mean + c * sd;
  return keep;
}
}  // namespace

namespace {
// The edge points whose directions are not outliers (both signs of each, as points on the
// sphere), with their indices into `edge`.
void usable_directions(const Points& edge, const std::vector<Vector3d>& edge_dirs, Points& usable,
                       std::vector<int>& usable_index) {
  Points both;
  std::vector<int> owner;
  for (std::size_t j = 0; j < edge_dirs.size(); ++j)
    if (edge_dirs[j].norm() > 0.5) {
      both.push_back(edge_dirs[j]), both.push_back(-edge_dirs[j]);
      owner.push_back(static_cast<int>(j)), owner.push_back(static_cast<int>(j));
    }
  const std::vector<std::uint8_t> inlier = sphere_inliers(both, 5, 2.0);
  std::vector<std::uint8_t> keep(edge.size(), 0);
  for (std::size_t k = 0; k < both.size(); ++k)
    if (inlier[k]) keep[static_cast<std::size_t>(owner[k])] = 1;
  for (std::size_t j = 0; j < edge.size(); ++j)
    if (keep[j]) usable.push_back(edge[j]), usable_index.push_back(static_cast<int>(j));
  if (usable.size() < 3) {
    throw StageError("registration", "fewer than 3 usable edge directions in the scan");
  }
}

// Translation-only ICP in location space with R fixed in T; the first steps take every pair
// (a shift larger than the pair limit must still be seen). Returns the RMS.
double shift_onto_edge(const Points& path, const Points& edge, const RegistrationParams& p,
                       Isometry3d& T) {
  pcl::KdTreeFLANN<pcl::PointXYZ> et;
  et.setInputCloud(to_pcl(edge));
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  const double max2 = p.max_pair_distance_m * p.max_pair_distance_m;
  double rms = std::numeric_limits<double>::infinity();
  for (int it = 0; it < p.max_iterations; ++it) {
    Vector3d shift = Vector3d::Zero();
    double ss = 0.0;
    int n = 0;
    for (const auto& x : path) {
      const Vector3d y = T * x;
      if (tree_nearest(et, y, idx, d2) && (it < 3 || d2[0] <= max2)) {
        shift += edge[static_cast<std::size_t>(idx[0])] - y;
        ss += d2[0];
        ++n;
      }
    }
    if (n < 3) {
      throw StageError("registration", "fewer than 3 path points within " +
                                           std::to_string(p.max_pair_distance_m * 1e3) +
                                           " mm of the edge points after the rotation");
    }
    T.translation() += shift / n;
    const double now = std::sqrt(ss / n);
    if (std::abs(rms - now) < 1e-10) break;
    rms = now;
  }
  return rms;
}
}  // namespace

PathRegistration register_path_directions(const Points& path, const Points& edge,
                                          const std::vector<Vector3d>& edge_dirs,
                                          const RegistrationParams& p) {
  check_sets(path, edge);
  if (edge_dirs.size() != edge.size()) {
    throw StageError("registration", "got " + std::to_string(edge_dirs.size()) +
                                         " edge directions for " + std::to_string(edge.size()) +
                                         " edge points");
  }
  Points usable;
  std::vector<int> usable_index;
  usable_directions(edge, edge_dirs, usable, usable_index);
  const std::vector<Vector3d> t = path_directions(path, p.direction_window_m);
  const Points tangents(t.begin(), t.end());
  const Pca pc = pca(path);
  // Candidates: the usable edge points within twice the pair limit of each path point.
  pcl::KdTreeFLANN<pcl::PointXYZ> ut;
  ut.setInputCloud(to_pcl(usable));
  std::vector<std::vector<int>> cand(path.size());
  {
    std::vector<int> idx;
    std::vector<float> d2;
    for (std::size_t i = 0; i < path.size(); ++i)
      if (ut.radiusSearch(pt(path[i]), 2.0 * p.max_pair_distance_m, idx, d2) > 0)
        for (int k : idx) cand[i].push_back(usable_index[static_cast<std::size_t>(k)]);
  }
  // Straight path: the tangents form one cluster; a turn about the line is not observable.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (const auto& x : tangents) M += x * x.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M / static_cast<double>(tangents.size()));
  Matrix3d R = Matrix3d::Identity();
  PathRegistration out;
  if (es.eigenvalues()(1) < 0.01) {
    const Vector3d a = es.eigenvectors().col(2);
    Vector3d mean = Vector3d::Zero();
    for (int j : usable_index) {
      const Vector3d& d = edge_dirs[static_cast<std::size_t>(j)];
      mean += d.dot(a) > 0 ? d : Vector3d(-d);
    }
    if (mean.norm() > 1e-9) R = Eigen::Quaterniond::FromTwoVectors(a, mean.normalized()).matrix();
    out.starts = 1;
  } else {
    double best = std::numeric_limits<double>::infinity();
    const std::vector<Isometry3d> starts = start_transforms(path, p.initial_angle_rad);
    out.starts = static_cast<int>(starts.size());
    for (std::size_t k = 0; k < starts.size(); ++k) {
      const auto [Rk, rms] =
          sphere_icp(tangents, edge_dirs, cand, starts[k].linear(), p.max_iterations);
      if (rms < best) best = rms, R = Rk, out.best_start = static_cast<int>(k);
    }
  }
  // The rotation about the path's centroid, then the shift onto the edge points.
  Isometry3d T = Isometry3d::Identity();
  T.linear() = R;
  T.translation() = pc.mean - R * pc.mean;
  double rms = shift_onto_edge(path, edge, p, T);
  // Polish: location-space ICP (rotation and translation) from there; the direction-space
  // rotation leaves what the directions cannot see (a turn about a circle's axis) to it.
  if (p.direction_polish) {
    const PathRegistration polished = register_path(path, edge, p, T);
    T = polished.T;
    rms = polished.rms_m;
  }
  out.T = T;
  out.rms_m = rms;
  return out;
}

std::pair<double, double> nearest_distances(const Points& a, const Points& b) {
  if (b.empty()) throw StageError("registration", "no scan points to compare the path with");
  pcl::KdTreeFLANN<pcl::PointXYZ> t;
  t.setInputCloud(to_pcl(b));
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<double> d;
  double sum = 0.0;
  for (const auto& p : a) {
    t.nearestKSearch(pt(p), 1, idx, d2);
    d.push_back(std::sqrt(static_cast<double>(d2[0])));
    sum += d2[0];
  }
  if (d.empty()) return {0.0, 0.0};
  return {std::sqrt(sum / static_cast<double>(d.size())), median(d)};
}

}  // namespace tracetwin::core
