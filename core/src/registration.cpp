#include "tracetwin/core/registration.hpp"

#include <cmath>
#include <limits>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

Isometry3d horn_fit(const Points& from, const Points& to) {
  if (from.size() != to.size() || from.size() < 3) {
    throw StageError("registration", "Horn's method needs at least 3 point pairs");
  }
  Vector3d ca = Vector3d::Zero(), cb = Vector3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) ca += from[i], cb += to[i];
  ca /= static_cast<double>(from.size());
  cb /= static_cast<double>(from.size());
  Matrix3d S = Matrix3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) S += (from[i] - ca) * (to[i] - cb).transpose();
  const double Sxx = S(0, 0), Sxy = S(0, 1), Sxz = S(0, 2), Syx = S(1, 0), Syy = S(1, 1),
               Syz = S(1, 2), Szx = S(2, 0), Szy = S(2, 1), Szz = S(2, 2);
  Eigen::Matrix4d N;
  N << Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx,  //
      Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz,   //
      Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy,  //
      Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(N);
  const Eigen::Vector4d q = es.eigenvectors().col(3);  // largest eigenvalue
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  T.translation() = cb - T.linear() * ca;
  return T;
}

namespace {
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Points& p) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& x : p)
    c->push_back(pcl::PointXYZ(static_cast<float>(x.x()), static_cast<float>(x.y()),
                               static_cast<float>(x.z())));
  return c;
}
pcl::PointXYZ pt(const Vector3d& x) {
  return {static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z())};
}

// ICP from one start; returns the final transform and RMS.
std::pair<Isometry3d, double> icp(const Points& path, const Points& edge,
                                  pcl::KdTreeFLANN<pcl::PointXYZ>& tree, Isometry3d T,
                                  const RegistrationParams& p) {
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  double rms = std::numeric_limits<double>::infinity();
  const double max2 = p.max_pair_distance_m * p.max_pair_distance_m;
  for (int it = 0; it < p.max_iterations; ++it) {
    Points from, to;
    double ss = 0.0;
    for (const auto& x : path) {
      const Vector3d y = T * x;
      if (tree.nearestKSearch(pt(y), 1, idx, d2) != 1 || d2[0] > max2) continue;
      from.push_back(y);
      to.push_back(edge[static_cast<std::size_t>(idx[0])]);
      ss += d2[0];
    }
    if (from.size() < 3) return {T, std::numeric_limits<double>::infinity()};
    const double now = std::sqrt(ss / static_cast<double>(from.size()));
    T = horn_fit(from, to) * T;
    if (std::abs(rms - now) < 1e-9) {
      rms = now;
      break;
    }
    rms = now;
  }
  return {T, rms};
}
}  // namespace

PathRegistration register_path(const Points& path, const Points& edge,
                               const RegistrationParams& p) {
  if (path.size() < 3) throw StageError("registration", "the path has fewer than 3 points");
  if (edge.size() < 3) {
    throw StageError("registration",
                     "the scan has fewer than 3 edge points to register the path to");
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(edge));
  const Pca c = pca(path);
  std::vector<Isometry3d> starts{Isometry3d::Identity()};
  for (int a = 0; a < 3; ++a)
    for (double s : {-1.0, 1.0}) {
      Isometry3d T = Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(s * p.initial_angle_rad, c.axes.col(a)).toRotationMatrix();
      T.translation() = c.mean - T.linear() * c.mean;  // about the path's centroid
      starts.push_back(T);
    }
  PathRegistration out;
  out.rms_m = std::numeric_limits<double>::infinity();
  out.starts = static_cast<int>(starts.size());
  for (std::size_t k = 0; k < starts.size(); ++k) {
    const auto [T, rms] = icp(path, edge, tree, starts[k], p);
    if (rms < out.rms_m) {
      out.rms_m = rms;
      out.T = T;
      out.best_start = static_cast<int>(k);
    }
  }
  if (!std::isfinite(out.rms_m)) {
    throw StageError("registration", "no start brought the path within " +
                                         std::to_string(p.max_pair_distance_m * 1e3) +
                                         " mm of the edge points");
  }
  return out;
}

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
    if (!edge.empty() &&
        et.radiusSearch(pt(path[i]), p.radius_m, idx, d2) >= static_cast<int>(need)) {
      for (int k : idx) ns.push_back(edge[static_cast<std::size_t>(k)]);
    } else if (!surface.empty()) {
      st.nearestKSearch(pt(path[i]), p.surface_k, idx, d2);
      for (int k : idx) ns.push_back(surface[static_cast<std::size_t>(k)]);
    }
    const LocalFit fp = local_fit(np, p.degree);
    const Vector3d h = fp.frame.axes.transpose() * (path[i] - fp.frame.mean);
    double y = eval_polynomial(fp.poly, h.x(), fp.scale);
    if (ns.size() >= need && p.alpha < 1.0) {
      const LocalFit fs = local_fit(ns, p.degree);
      // Orient the surface frame's first axis like the path's, so x̂_S runs the same way.
      Eigen::Matrix3d A = fs.frame.axes;
      if (A.col(0).dot(fp.frame.axes.col(0)) < 0) A.col(0) = -A.col(0), A.col(1) = -A.col(1);
      const double xs = A.col(0).dot(path[i] - fs.frame.mean);
      const double sign = A.col(1).dot(fp.frame.axes.col(1)) < 0 ? -1.0 : 1.0;
      Eigen::VectorXd coeff = fs.poly;
      if (A.col(0).dot(fs.frame.axes.col(0)) < 0) {  // x flipped: f(−x), and y flipped with it
        for (Eigen::Index j = 1; j < coeff.size(); j += 2) coeff(j) = -coeff(j);
        coeff = -coeff;
      }
      const double ys = sign * eval_polynomial(coeff, xs, fs.scale);
      y = p.alpha * y + (1.0 - p.alpha) * ys;
    }
    const Vector3d full = fp.frame.mean + fp.frame.axes.col(0) * h.x() + fp.frame.axes.col(1) * y;
    out[i] = path[i] + p.beta * (full - path[i]);
  }
  return out;
}

}  // namespace tracetwin::core
