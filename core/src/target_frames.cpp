#include "tracetwin/core/target_frames.hpp"

#include <algorithm>
#include <cmath>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Eigenvalues>

#include "pcl_points.hpp"
#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

using Eigen::Vector3d;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

using detail::to_pcl;

namespace {
// Of the neighbours `nb` of path point i, the face points whose normal is the tool's there:
// not edge points; the surface the tool follows contains the path's direction, so faces whose
// normals are not nearly perpendicular to it (the end face of a box at the end of an edge) are
// left out when enough others remain; with slab_m, a slab across the path (on a face curved
// along the path the normal turns within the sphere: the slab holds the points whose normal is
// the path point's). The direction over ± 4 points (± 6 mm at the 1.5 mm spacing): a
// neighbour's chord turns with the hand's noise.
std::vector<int> face_under(const Points& path, std::size_t i, const SurfaceCloud& cloud,
                            const std::vector<int>& nb, double slab_m) {
  const Vector3d& x = path[i];
  const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(path.size() - 1, i + 1);
  const Vector3d t = (path[b] - path[a]).norm() > 1e-12 ? Vector3d((path[b] - path[a]).normalized())
                                                        : Vector3d::Zero();
  const double across = std::sin(25.0 * M_PI / 180.0);
  std::vector<int> face, along;
  for (int k : nb) {
    if (cloud.edge[static_cast<std::size_t>(k)]) continue;
    face.push_back(k);
    if (std::abs(cloud.normals[static_cast<std::size_t>(k)].dot(t)) < across) along.push_back(k);
  }
  if (along.size() >= 5) face = along;
  if (slab_m > 0.0) {
    const std::size_t a4 = i >= 4 ? i - 4 : 0, b4 = std::min(path.size() - 1, i + 4);
    const Vector3d chord = path[b4] - path[a4];
    if (chord.norm() > 1e-9) {
      const Vector3d dir = chord.normalized();
      std::vector<int> slab;
      for (int k : face)
        if (std::abs(dir.dot(cloud.points[static_cast<std::size_t>(k)] - x)) <= slab_m)
          slab.push_back(k);
      if (slab.size() >= 20) face = slab;
    }
  }
  if (face.empty()) face = nb;
  return face;
}

// A flat face gives a large tight cluster of normals (within 8°). The largest cluster, then the
// largest among the normals left; if the second is at least half as big (two faces meet here),
// the one more aligned with the reference. The narrow band of blended normals MLS leaves along
// an edge is a small cluster and loses. Then the cluster averaged, and once more around its
// mean with a narrower cone (4°).
Vector3d face_normal(const SurfaceCloud& cloud, const std::vector<int>& face,
                     const Vector3d& reference) {
  const double tight = std::cos(8.0 * M_PI / 180.0);
  auto largest = [&](const std::vector<int>& pool, int& size) {
    std::size_t best = 0;
    size = -1;
    for (std::size_t a = 0; a < pool.size(); ++a) {
      const Vector3d& na = cloud.normals[static_cast<std::size_t>(pool[a])];
      int sup = 0;
      for (int k : pool) sup += na.dot(cloud.normals[static_cast<std::size_t>(k)]) > tight;
      if (sup > size) size = sup, best = a;
    }
    return cloud.normals[static_cast<std::size_t>(pool[best])];
  };
  int s1 = 0, s2 = 0;
  const Vector3d c1 = largest(face, s1);
  std::vector<int> rest;
  for (int k : face)
    if (cloud.normals[static_cast<std::size_t>(k)].dot(c1) <= tight) rest.push_back(k);
  Vector3d ns = c1;
  if (!rest.empty()) {
    const Vector3d c2 = largest(rest, s2);
    if (2 * s2 >= s1 && c2.dot(reference) > c1.dot(reference)) ns = c2;
  }
  Vector3d n = Vector3d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    const double cone = pass == 0 ? tight : std::cos(4.0 * M_PI / 180.0);
    Vector3d m = Vector3d::Zero();
    for (int k : face)
      if (cloud.normals[static_cast<std::size_t>(k)].dot(ns) > cone)
        m += cloud.normals[static_cast<std::size_t>(k)];
    if (m.norm() < 1e-9) break;
    n = m;
    ns = m.normalized();
  }
  if (n.norm() < 1e-9)
    throw StageError("target frames", "the normals near a path point cancel out");
  return n.normalized();
}
}  // namespace

std::vector<Vector3d> path_normals(const Points& path, const SurfaceCloud& cloud, double radius_m,
                                   const Vector3d& reference, double slab_m) {
  if (cloud.points.empty()) throw StageError("target frames", "the processed cloud is empty");
  Cloud::Ptr s = to_pcl(cloud.points);
  pcl::KdTreeFLANN<pcl::PointXYZ> st;
  st.setInputCloud(s);
  std::vector<Vector3d> out;
  std::vector<int> nb;
  std::vector<float> nd;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vector3d& x = path[i];
    const pcl::PointXYZ q(static_cast<float>(x.x()), static_cast<float>(x.y()),
                          static_cast<float>(x.z()));
    if (st.radiusSearch(q, radius_m, nb, nd) == 0) st.nearestKSearch(q, 5, nb, nd);
    out.push_back(face_normal(cloud, face_under(path, i, cloud, nb, slab_m), reference));
  }
  return out;
}

std::vector<Vector3d> smooth_normals(const Points& path, const std::vector<Vector3d>& normals,
                                     double half_window_m) {
  if (normals.size() != path.size()) {
    throw StageError("target frames", "got " + std::to_string(normals.size()) + " normals for " +
                                          std::to_string(path.size()) + " path points");
  }
  if (half_window_m <= 0.0) return normals;
  const std::vector<double> s = arc_lengths(path);
  // Over the window the normal is fitted as a + b·(s − s_i) (least squares) and a taken: the
  // plain mean where the window is whole, and no bias where it is cut by the path's end on a
  // face curved along the path (the wave slab's ends: the one-sided mean lay 8° off).
  auto fit = [&](std::size_t i, std::size_t lo, std::size_t hi, const auto& keep, Vector3d& slope) {
    double s0 = 0, s1 = 0, s2 = 0;
    Vector3d m0 = Vector3d::Zero(), m1 = Vector3d::Zero();
    for (std::size_t k = lo; k <= hi; ++k) {
      if (!keep(k)) continue;
      const double d = s[k] - s[i];
      s0 += 1, s1 += d, s2 += d * d;
      m0 += normals[k], m1 += d * normals[k];
    }
    const double det = s0 * s2 - s1 * s1;
    if (s0 < 3 || det < 1e-12 * std::max(1.0, s0 * s2)) {
      slope = Vector3d::Zero();
      return Vector3d(s0 > 0 ? Vector3d(m0 / s0) : Vector3d::Zero());
    }
    slope = (s0 * m1 - s1 * m0) / det;
    return Vector3d((s2 * m0 - s1 * m1) / det);
  };
  std::vector<Vector3d> out(normals.size());
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    while (s[i] - s[lo] > half_window_m) ++lo;
    while (hi + 1 < path.size() && s[hi + 1] - s[i] <= half_window_m) ++hi;
    Vector3d slope;
    const Vector3d m = fit(
        i, lo, hi, [](std::size_t) { return true; }, slope);
    if (m.norm() < 1e-9) {
      out[i] = normals[i];
      continue;
    }
    // Once more without the normals more than 5° from that line (a few wrong ones near a
    // corner or the path's end would otherwise pull it).
    const Vector3d first = m.normalized();
    Vector3d unused;
    const Vector3d m2 = fit(
        i, lo, hi,
        [&](std::size_t k) {
          const Vector3d pred = m + slope * (s[k] - s[i]);
          return pred.norm() > 1e-9 &&
                 normals[k].dot(pred.normalized()) > std::cos(5.0 * M_PI / 180.0);
        },
        unused);
    out[i] = m2.norm() > 1e-9 ? Vector3d(m2.normalized()) : first;
  }
  return out;
}

namespace {
Vector3d direction_at(const Points& p, std::size_t i) {
  const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(p.size() - 1, i + 1);
  const Vector3d d = p[b] - p[a];
  if (d.norm() < 1e-12)
    throw StageError("target frames", "two path points coincide at " + std::to_string(i));
  return d.normalized();
}
}  // namespace

std::vector<Eigen::Isometry3d> contact_frames(const Points& path,
                                              const std::vector<Vector3d>& normals, bool flip) {
  ContactFrameOptions o;
  o.flip_direction = flip;
  return contact_frames(path, normals, o);
}

std::vector<Eigen::Isometry3d> contact_frames(const Points& path,
                                              const std::vector<Vector3d>& normals,
                                              const ContactFrameOptions& o) {
  if (path.size() < 2 || normals.size() != path.size()) {
    throw StageError("target frames", "needs a path of at least 2 points and one normal per point");
  }
  const std::vector<double> s = arc_lengths(path);
  std::vector<Eigen::Isometry3d> out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    Vector3d D;
    if (o.direction_window_m > 0.0) {
      D = chord_direction(path, s, i, o.direction_window_m);
      if (D.isZero())
        throw StageError("target frames", "two path points coincide at " + std::to_string(i));
    } else {
      D = direction_at(path, i);
    }
    if (o.flip_direction) D = -D;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (o.fixed_x) {
      // N kept; x the fixed direction made perpendicular to it.
      const Vector3d N = normals[i].normalized();
      Vector3d x = *o.fixed_x - o.fixed_x->dot(N) * N;
      if (x.norm() < 1e-6) x = D - D.dot(N) * N;
      if (x.norm() < 1e-9)
        throw StageError("target frames",
                         "the normal is parallel to the path at " + std::to_string(i));
      x.normalize();
      const Vector3d z = -N, y = z.cross(x);
      T.linear() << x, y, z;
    } else {
      // D is kept; N is re-orthogonalised by a double cross product (§6.6).
      const Vector3d side = normals[i].cross(D);
      if (side.norm() < 1e-9)
        throw StageError("target frames",
                         "the normal is parallel to the path at " + std::to_string(i));
      const Vector3d N = D.cross(side.normalized());
      const Vector3d z = -N, x = D, y = z.cross(x);
      T.linear() << x, y, z;
    }
    T.translation() = path[i];
    out.push_back(T);
  }
  return out;
}

std::vector<Eigen::Isometry3d> non_contact_frames(const Points& path,
                                                  const std::vector<Vector3d>& normals,
                                                  const Vector3d& robot) {
  if (path.empty() || normals.size() != path.size()) {
    throw StageError("target frames", "needs one normal per path point");
  }
  Vector3d mu = Vector3d::Zero();
  for (const auto& p : path) mu += p;
  mu /= static_cast<double>(path.size());
  const Vector3d R0 = mu - robot;
  std::vector<Eigen::Isometry3d> out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vector3d N = normals[i].normalized();
    Vector3d x = R0.cross(N);
    if (x.norm() < 1e-9) x = N.unitOrthogonal();
    x.normalize();
    const Vector3d z = -N, y = z.cross(x);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() << x, y, z;
    T.translation() = path[i];
    out.push_back(T);
  }
  return out;
}

}  // namespace tracetwin::core
