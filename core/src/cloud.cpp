#include "tracetwin/core/cloud.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>
#include <Eigen/Eigenvalues>

#include "pcl_points.hpp"
#include "point_index.hpp"
#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

using Eigen::Vector3d;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

using detail::to_pcl;

Eigen::AlignedBox3d crop_box(const Points& path, double crop_radius_m) {
  Eigen::AlignedBox3d box;
  for (const auto& x : path) box.extend(x);
  box.min().array() -= crop_radius_m;
  box.max().array() += crop_radius_m;
  return box;
}

Points SurfaceCloud::edge_points() const {
  Points e;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (edge[i]) e.push_back(points[i]);
  return e;
}

namespace {
// MLS's search, answered from one batch search: moving least squares asks for the
// neighbourhood of each of its input points in turn (by index, at its search radius); these are
// found for all of them at once (point_index.hpp) and handed out. Any other search goes to the
// kd-tree it derives from.
class BatchedRadiusSearch : public pcl::search::KdTree<pcl::PointXYZ> {
 public:
  BatchedRadiusSearch(const Cloud& input, double radius)
      : pcl::search::KdTree<pcl::PointXYZ>(false), radius_(radius) {
    const Points pts = detail::from_pcl(input);
    detail::PointIndex(pts).radius(pts, radius, false, near_, near_d2_);
  }
  using pcl::search::KdTree<pcl::PointXYZ>::radiusSearch;
  int radiusSearch(pcl::index_t index, double radius, pcl::Indices& k_indices,
                   std::vector<float>& k_sqr_distances, unsigned int max_nn) const override {
    const auto i = static_cast<std::size_t>(index);
    const bool cached = radius == radius_ && max_nn == 0 && input_ &&
                        input_->size() == near_.size() && (!indices_ || indices_->empty());
    if (!cached || i >= near_.size())
      return pcl::search::KdTree<pcl::PointXYZ>::radiusSearch(index, radius, k_indices,
                                                              k_sqr_distances, max_nn);
    k_indices.assign(near_[i].begin(), near_[i].end());
    k_sqr_distances = near_d2_[i];
    return static_cast<int>(k_indices.size());
  }

 private:
  double radius_;
  std::vector<std::vector<int>> near_;  // each input point's neighbours within radius_
  std::vector<std::vector<float>> near_d2_;
};

// Radius outlier removal as pcl::RadiusOutlierRemoval does it on a dense cloud: a point stays
// when its min_neighbours + 1 nearest (itself among them) lie within `radius`.
Cloud radius_outliers_removed(const Cloud& c, double radius, int min_neighbours) {
  const Points pts = detail::from_pcl(c);
  const int k = min_neighbours + 1;
  std::vector<int> nb;
  std::vector<float> nd;
  detail::PointIndex(pts).knn(pts, k, nb, nd);
  const double r2 = radius * radius;
  Cloud out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const std::size_t last = i * static_cast<std::size_t>(k) + static_cast<std::size_t>(k - 1);
    if (nb[last] >= 0 && !(r2 < nd[last])) out.push_back(c[i]);
  }
  return out;
}

// Statistical outlier removal against the neighbourhood: d_i is a point's mean distance to its
// k nearest neighbours, r_i = d_i / median of their d_j (1 where the sampling is even, however
// sparse), and a point goes when r_i > μ + c·σ of all r (`limit`: that bound, given when
// positive, set when not).
Cloud local_statistical_outliers_removed(const Cloud::Ptr& c, int k, double c_sigma,
                                         double& limit) {
  const std::size_t n = c->size();
  const Points pts = detail::from_pcl(*c);
  // k + 1 nearest: the first is the point itself.
  const int kk = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(k) + 1, n));
  std::vector<int> nb;
  std::vector<float> nd;
  detail::PointIndex(pts).knn(pts, kk, nb, nd);
  std::vector<std::vector<int>> nbs(n);
  std::vector<double> d(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t row = i * static_cast<std::size_t>(kk);
    nbs[i].assign(nb.begin() + static_cast<std::ptrdiff_t>(row),
                  nb.begin() + static_cast<std::ptrdiff_t>(row + static_cast<std::size_t>(kk)));
    double s = 0.0;
    for (int j = 1; j < kk; ++j)
      s += std::sqrt(static_cast<double>(nd[row + static_cast<std::size_t>(j)]));
    d[i] = kk > 1 ? s / static_cast<double>(kk - 1) : 0.0;
  }
  std::vector<double> r(n, 1.0), theirs;
#pragma omp parallel for schedule(dynamic, 512) num_threads(2) firstprivate(theirs)
  for (std::size_t i = 0; i < n; ++i) {
    theirs.clear();
    for (std::size_t j = 1; j < nbs[i].size(); ++j)
      theirs.push_back(d[static_cast<std::size_t>(nbs[i][j])]);
    if (!theirs.empty()) {
      const auto mid = theirs.begin() + static_cast<std::ptrdiff_t>(theirs.size() / 2);
      std::nth_element(theirs.begin(), mid, theirs.end());
      r[i] = *mid > 0.0 ? d[i] / *mid : 1.0;
    }
  }
  // The ratios' centre and spread taken robustly (median, 1.4826 × MAD): the outliers do not
  // widen the bound that is to find them.
  if (!(limit > 0.0)) {
    const double mid = median(r);
    std::vector<double> dev(n);
    for (std::size_t i = 0; i < n; ++i) dev[i] = std::abs(r[i] - mid);
    limit = mid + c_sigma * kMadToSigma * median(dev);
  }
  Cloud out;
  for (std::size_t i = 0; i < n; ++i)
    if (r[i] <= limit) out.push_back((*c)[i]);
  return out;
}
}  // namespace

namespace {
// Crop: the points within crop_radius of the path (a box around the path first: most of a
// 300k-point frame is far from it).
Cloud::Ptr crop_to_path(const Points& cloud, const Points& path, const CloudParams& p) {
  Cloud::Ptr c(new Cloud);
  const double r2 = p.crop_radius_m * p.crop_radius_m;
  const Eigen::AlignedBox3d box = crop_box(path, p.crop_radius_m);
  std::vector<std::size_t> in_box;
  Points queries;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (box.contains(cloud[i])) in_box.push_back(i), queries.push_back(cloud[i]);
  std::vector<int> nearest;
  std::vector<float> d2;
  detail::PointIndex(path).knn(queries, 1, nearest, d2);
  std::vector<char> near(cloud.size(), 0);
  for (std::size_t q = 0; q < in_box.size(); ++q) near[in_box[q]] = nearest[q] >= 0 && d2[q] <= r2;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (near[i])
      c->push_back(pcl::PointXYZ(static_cast<float>(cloud[i].x()), static_cast<float>(cloud[i].y()),
                                 static_cast<float>(cloud[i].z())));
  if (c->empty()) {
    std::ostringstream m;
    m << "no scan point lies within " << p.crop_radius_m * 1e3 << " mm of the path ("
      << cloud.size() << " points scanned): is the scan of the right place, and the path in the "
      << "same frame?";
    throw StageError("cloud", m.str());
  }
  return c;
}

// Voxel thinning at voxel_m, coarser in one step where more than max_points remain (a
// surface's count goes with 1 / leaf²); the leaf used goes to `leaf_used_m`.
Cloud::Ptr thinned_to_budget(const Cloud::Ptr& c, const CloudParams& p, double& leaf_used_m) {
  auto thinned = [&](double leaf_m) {
    Cloud::Ptr v(new Cloud);
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(c);
    const auto leaf = static_cast<float>(leaf_m);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.filter(*v);
    return v;
  };
  leaf_used_m = p.voxel_m;
  Cloud::Ptr v = thinned(leaf_used_m);
  if (p.max_points > 0 && v->size() > static_cast<std::size_t>(p.max_points)) {
    leaf_used_m *= std::sqrt(static_cast<double>(v->size()) / static_cast<double>(p.max_points));
    v = thinned(leaf_used_m);
  }
  return v;
}

// Radius, then statistical outlier removal (local or PCL's global rule).
Cloud::Ptr outliers_removed(const Cloud::Ptr& c, const CloudParams& p, SurfaceCloud& out) {
  Cloud::Ptr c2(
      new Cloud(radius_outliers_removed(*c, p.outlier_radius_m, p.outlier_min_neighbours)));
  out.after_radius = c2->size();
  Cloud::Ptr c3(new Cloud);
  if (c2->size() > static_cast<std::size_t>(p.sor_neighbours) && p.sor_local) {
    *c3 = local_statistical_outliers_removed(c2, p.sor_neighbours, p.sor_stddev,
                                             out.outlier_ratio_limit);
  } else if (c2->size() > static_cast<std::size_t>(p.sor_neighbours)) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(c2);
    sor.setMeanK(p.sor_neighbours);
    sor.setStddevMulThresh(p.sor_stddev);
    sor.filter(*c3);
  } else {
    *c3 = *c2;
  }
  out.after_statistical = c3->size();
  if (c3->size() < 10) {
    throw StageError("cloud", "only " + std::to_string(c3->size()) +
                                  " points survive outlier removal (of " +
                                  std::to_string(out.cropped) + " near the path)");
  }
  return c3;
}

// Moving least squares with normals, the normals turned toward the scanner (`origin`), in the
// input's order; points MLS found no fit for are left out.
void smoothed_with_normals(const Cloud::Ptr& c, const Vector3d& origin, const CloudParams& p,
                           SurfaceCloud& out) {
  pcl::PointCloud<pcl::PointNormal> mls_out;
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new BatchedRadiusSearch(*c, p.mls_radius_m));
  mls.setInputCloud(c);
  mls.setSearchMethod(tree);
  mls.setComputeNormals(true);
  mls.setPolynomialOrder(p.mls_order);
  mls.setSearchRadius(p.mls_radius_m);
  // Both cores (compute_seconds is wall time); each point's fit is independent of the others,
  // and the output is put back in input order below, so the result does not depend on the
  // threads' schedule.
  mls.setNumberOfThreads(2);
  mls.process(mls_out);
  const pcl::PointIndicesPtr from = mls.getCorrespondingIndices();
  if (!from || from->indices.size() != mls_out.size())
    throw StageError("cloud", "moving least squares lost track of its input points");
  std::vector<std::size_t> order(mls_out.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return from->indices[a] < from->indices[b]; });
  for (const std::size_t oi : order) {
    const auto& q = mls_out[oi];
    const Vector3d x(q.x, q.y, q.z), n(q.normal_x, q.normal_y, q.normal_z);
    if (!x.allFinite() || !n.allFinite() || n.norm() < 0.5) continue;  // MLS found no fit
    out.points.push_back(x);
    out.normals.push_back((origin - x).dot(n) < 0 ? -n.normalized() : n.normalized());
  }
  if (out.points.size() < 10) throw StageError("cloud", "moving least squares left too few points");
}

// Curvature (surface variation) by PCA of the neighbours within curvature_radius; edges: the
// top edge_fraction of it, or (edge_curvature >= 0) the points at or above that curvature.
void mark_edges(const CloudParams& p, SurfaceCloud& out, double edge_curvature = -1.0) {
  // Unsorted neighbours: their sums do not need an order.
  std::vector<std::vector<int>> nbs;
  std::vector<std::vector<float>> nds;
  detail::PointIndex(out.points).radius(out.points, p.curvature_radius_m, false, nbs, nds);
  out.curvature.assign(out.points.size(), 0.0);
  // Each point's curvature on its own (both cores, each result at its point's index).
#pragma omp parallel for schedule(dynamic, 256) num_threads(2)
  for (std::size_t i = 0; i < out.points.size(); ++i) {
    const std::vector<int>& nb = nbs[i];
    if (nb.size() < 5) continue;
    Vector3d mean = Vector3d::Zero();
    for (int k : nb) mean += out.points[static_cast<std::size_t>(k)];
    mean /= static_cast<double>(nb.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int k : nb) {
      const Vector3d d = out.points[static_cast<std::size_t>(k)] - mean;
      cov += d * d.transpose();
    }
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
    const double sum = ev.sum();
    out.curvature[i] = sum > 0 ? std::max(0.0, ev[0]) / sum : 0.0;
  }
  double threshold = edge_curvature;
  if (threshold < 0.0) {
    std::vector<double> sorted = out.curvature;
    const auto k = static_cast<std::size_t>(
        std::floor((1.0 - p.edge_fraction) * static_cast<double>(sorted.size())));
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(std::min(k, sorted.size() - 1)),
                     sorted.end());
    threshold = sorted[std::min(k, sorted.size() - 1)];
  }
  out.edge_curvature = threshold;
  out.edge.assign(out.points.size(), 0);
  for (std::size_t i = 0; i < out.points.size(); ++i)
    out.edge[i] = out.curvature[i] >= threshold && threshold > 0.0;
}
}  // namespace

SurfaceCloud process_cloud(const Points& cloud, const Vector3d& origin, const Points& path,
                           const CloudParams& p) {
  SurfaceCloud out;
  out.input = cloud.size();
  if (cloud.empty()) throw StageError("cloud", "the scan has no points");
  if (path.empty()) throw StageError("cloud", "no path to crop the scan around");
  Cloud::Ptr c = crop_to_path(cloud, path, p);
  out.cropped = c->size();
  if (p.voxel_m > 0.0) c = thinned_to_budget(c, p, out.voxel_m);
  smoothed_with_normals(outliers_removed(c, p, out), origin, p, out);
  mark_edges(p, out);
  return out;
}

double cloud_reach_m(const CloudParams& p) {
  return 2.0 * p.outlier_radius_m + p.mls_radius_m + p.curvature_radius_m + p.corner_radius_m;
}

std::vector<Eigen::AlignedBox3d> crop_boxes(const std::vector<Points>& paths,
                                            double crop_radius_m) {
  std::vector<Eigen::AlignedBox3d> out;
  for (const Points& path : paths) out.push_back(crop_box(path, crop_radius_m));
  return out;
}

bool within_any(const std::vector<Eigen::AlignedBox3d>& boxes, const Vector3d& x) {
  for (const auto& b : boxes)
    if (b.contains(x)) return true;
  return false;
}

SurfaceCloud update_cloud(const SurfaceCloud& before, const Points& merged, const Vector3d& origin,
                          const Points& path, const std::vector<Points>& regions,
                          const CloudParams& p) {
  if (regions.empty()) return before;
  // PCL's global rule has no bound to carry over: the whole cloud again.
  if (!p.sor_local) return process_cloud(merged, origin, path, p);
  const std::vector<Eigen::AlignedBox3d> inner = crop_boxes(regions, p.crop_radius_m);
  const std::vector<Eigen::AlignedBox3d> outer =
      crop_boxes(regions, p.crop_radius_m + cloud_reach_m(p));
  Points near;
  for (const auto& x : merged)
    if (within_any(outer, x)) near.push_back(x);
  SurfaceCloud part;
  part.input = near.size();
  part.outlier_ratio_limit = before.outlier_ratio_limit;
  if (near.empty()) throw StageError("cloud", "no scan point lies near the views added");
  Cloud::Ptr c = crop_to_path(near, path, p);
  part.cropped = c->size();
  if (before.voxel_m > 0.0) {
    // The voxels are aligned to the frame's axes, not to the cloud: the same cubes as before.
    CloudParams fixed = p;
    fixed.voxel_m = before.voxel_m;
    fixed.max_points = 0;
    c = thinned_to_budget(c, fixed, part.voxel_m);
  }
  smoothed_with_normals(outliers_removed(c, p, part), origin, p, part);
  mark_edges(p, part, before.edge_curvature);
  SurfaceCloud out;
  out.input = merged.size();
  out.cropped = before.cropped + part.cropped;
  out.after_radius = before.after_radius + part.after_radius;
  out.after_statistical = before.after_statistical + part.after_statistical;
  out.voxel_m = before.voxel_m;
  out.edge_curvature = before.edge_curvature;
  out.outlier_ratio_limit = before.outlier_ratio_limit;
  auto keep = [&out](const SurfaceCloud& from, std::size_t i) {
    out.points.push_back(from.points[i]);
    out.normals.push_back(from.normals[i]);
    out.curvature.push_back(from.curvature[i]);
    out.edge.push_back(from.edge[i]);
  };
  for (std::size_t i = 0; i < before.points.size(); ++i)
    if (!within_any(inner, before.points[i])) keep(before, i);
  for (std::size_t i = 0; i < part.points.size(); ++i)
    if (within_any(inner, part.points[i])) keep(part, i);
  return out;
}

namespace {
const double kFaceNormalCos = std::cos(10.0 * M_PI / 180.0);  // the normals of one face
const double kFacesApartSin = std::sin(30.0 * M_PI / 180.0);  // a corner's faces: ≥ 30° apart

// The largest cluster of normals (within 10° of one of at most 48 evenly spread candidates,
// counted over the whole set) among `set`; `nx`, `ny`, `nz`: scratch for the set's normals by
// component, side by side, in single precision (the count reads each of them 48 times, twice as
// many to a register as doubles; the cosines of unit normals need no more digits than floats
// keep to tell 10° apart).
void biggest_normal_cluster(const SurfaceCloud& cloud, const std::vector<int>& set,
                            std::vector<int>& members, std::vector<float>& nx,
                            std::vector<float>& ny, std::vector<float>& nz) {
  nx.resize(set.size()), ny.resize(set.size()), nz.resize(set.size());
  for (std::size_t k = 0; k < set.size(); ++k) {
    const Vector3d& n = cloud.normals[static_cast<std::size_t>(set[k])];
    nx[k] = static_cast<float>(n.x()), ny[k] = static_cast<float>(n.y()),
    nz[k] = static_cast<float>(n.z());
  }
  std::size_t best = 0;
  int bs = -1;
  const std::size_t stride = std::max<std::size_t>(1, set.size() / 48);
  const auto cos_face = static_cast<float>(kFaceNormalCos);
  for (std::size_t a = 0; a < set.size(); a += stride) {
    const float ax = nx[a], ay = ny[a], az = nz[a];
    int sup = 0;
    for (std::size_t k = 0; k < set.size(); ++k)
      sup += ax * nx[k] + ay * ny[k] + az * nz[k] > cos_face;
    if (sup > bs) bs = sup, best = a;
  }
  members.clear();
  if (set.empty()) return;
  for (int k : set)
    if (cloud.normals[static_cast<std::size_t>(set[best])].dot(
            cloud.normals[static_cast<std::size_t>(k)]) > kFaceNormalCos)
      members.push_back(k);
}

// The two faces among the non-edge neighbours `nb`: the largest cluster of normals, and the
// largest among the normals more than 30° from its mean (the corner needs faces at least that
// far apart: a face curved across the neighbourhood splits into several 10° clusters, and the
// two largest are often both of it).
void two_faces(const SurfaceCloud& cloud, const std::vector<int>& nb, std::vector<int>& f1,
               std::vector<int>& f2) {
  std::vector<int> pool, rest;
  for (int k : nb)
    if (!cloud.edge[static_cast<std::size_t>(k)]) pool.push_back(k);
  std::vector<float> nx, ny, nz;
  biggest_normal_cluster(cloud, pool, f1, nx, ny, nz);
  Vector3d m1 = Vector3d::Zero();
  for (int k : f1) m1 += cloud.normals[static_cast<std::size_t>(k)];
  const Vector3d c1 = m1.norm() > 1e-12 ? Vector3d(m1.normalized()) : Vector3d::UnitZ();
  const double apart = std::cos(30.0 * M_PI / 180.0);
  for (int k : pool)
    if (cloud.normals[static_cast<std::size_t>(k)].dot(c1) <= apart) rest.push_back(k);
  biggest_normal_cluster(cloud, rest, f2, nx, ny, nz);
}

// The plane n·x = d through a face's points (PCA).
void face_plane(const SurfaceCloud& cloud, const std::vector<int>& m, Vector3d& n, double& d) {
  Points pts;
  for (int k : m) pts.push_back(cloud.points[static_cast<std::size_t>(k)]);
  const Pca c = pca(pts);
  n = c.axes.col(2);
  d = n.dot(c.mean);
}

// A face's points at least exclude_m from the edge line (through `on` along `u`): outside
// MLS's rounding. A face curved along the edge turns its normals along it at 1/R (least-squares
// slope of n·u over the position a along the line); a plane fitted over |a| <= w lies about
// w²/(6R) inside the face, so only the points with |a| <= sqrt(6 R sagitta) are kept.
std::vector<int> away_from_edge(const SurfaceCloud& cloud, const std::vector<int>& m,
                                const Vector3d& on, const Vector3d& u, double exclude_m,
                                double sagitta_m, double radius_m) {
  std::vector<int> keep;
  std::vector<double> along;
  for (int k : m) {
    const Vector3d q = cloud.points[static_cast<std::size_t>(k)] - on;
    const double a = q.dot(u);
    if ((q - a * u).norm() >= exclude_m) keep.push_back(k), along.push_back(a);
  }
  if (sagitta_m <= 0.0 || keep.size() < 10) return keep;
  double sa = 0, sn = 0, saa = 0, san = 0;
  for (std::size_t j = 0; j < keep.size(); ++j) {
    const double nu = cloud.normals[static_cast<std::size_t>(keep[j])].dot(u);
    sa += along[j], sn += nu, saa += along[j] * along[j], san += along[j] * nu;
  }
  const double n = static_cast<double>(keep.size());
  const double var = saa - sa * sa / n;
  if (!(var > 0.0)) return keep;
  const double curv = std::abs((san - sa * sn / n) / var);  // 1/R
  const double w = std::sqrt(6.0 * sagitta_m / std::max(curv, 1e-9));
  if (w >= radius_m) return keep;
  std::vector<int> near;
  for (std::size_t j = 0; j < keep.size(); ++j)
    if (std::abs(along[j]) <= w) near.push_back(keep[j]);
  return near;
}

// The point of the planes' intersection line nearest to e: n1·x = d1, n2·x = d2, dir·x = dir·e.
Vector3d nearest_on_line(const Vector3d& n1, double d1, const Vector3d& n2, double d2,
                         const Vector3d& dir, const Vector3d& e) {
  Eigen::Matrix3d A;
  A << n1.transpose(), n2.transpose(), dir.transpose();
  return A.colPivHouseholderQr().solve(Vector3d(d1, d2, dir.dot(e)));
}

// One edge point's corner: the two faces in its neighbourhood (`nb`: the points within radius_m,
// nearest first) and their intersection line's point nearest to it; `keep_unfitted`: the point
// itself where no corner fits.
std::optional<Vector3d> corner_point_at(const SurfaceCloud& cloud, const std::vector<int>& nb,
                                        std::size_t i, double radius_m, double exclude_m,
                                        double sagitta_m, bool keep_unfitted) {
  const std::optional<Vector3d> unfitted =
      keep_unfitted ? std::optional<Vector3d>(cloud.points[i]) : std::nullopt;
  const Vector3d& e = cloud.points[i];
  if (nb.size() < 10) return unfitted;
  std::vector<int> f1, f2;
  two_faces(cloud, nb, f1, f2);
  if (f1.size() < 5 || f2.size() < 5) return unfitted;
  Vector3d n1, n2;
  double d1, d2;
  face_plane(cloud, f1, n1, d1);
  face_plane(cloud, f2, n2, d2);
  Vector3d dir = n1.cross(n2);
  if (dir.norm() < kFacesApartSin) return unfitted;  // faces nearly parallel: no corner
  if (exclude_m > 0.0) {
    // Each face refitted on its points away from the (first) edge line.
    const Vector3d on = nearest_on_line(n1, d1, n2, d2, dir, e);
    const Vector3d u = dir.normalized();
    const std::vector<int> g1 = away_from_edge(cloud, f1, on, u, exclude_m, sagitta_m, radius_m);
    const std::vector<int> g2 = away_from_edge(cloud, f2, on, u, exclude_m, sagitta_m, radius_m);
    if (g1.size() >= 5 && g2.size() >= 5) {
      face_plane(cloud, g1, n1, d1);
      face_plane(cloud, g2, n2, d2);
      dir = n1.cross(n2);
      if (dir.norm() < kFacesApartSin) return unfitted;
    }
  }
  return nearest_on_line(n1, d1, n2, d2, dir, e);
}
}  // namespace

Points corner_points(const SurfaceCloud& cloud, double radius_m, double exclude_m, double sagitta_m,
                     bool keep_unfitted, const std::vector<Eigen::AlignedBox3d>* within) {
  // The edge points' neighbourhoods (nearest first), then each edge point's corner fitted from
  // its own: both cores, each result at its edge point's place, collected in order.
  std::vector<std::size_t> edge;
  Points at;
  for (std::size_t i = 0; i < cloud.points.size(); ++i)
    if (cloud.edge[i] && (!within || within_any(*within, cloud.points[i])))
      edge.push_back(i), at.push_back(cloud.points[i]);
  std::vector<std::vector<int>> nbs;
  std::vector<std::vector<float>> nds;
  detail::PointIndex(cloud.points).radius(at, radius_m, true, nbs, nds);
  const auto n_edge = static_cast<std::ptrdiff_t>(edge.size());
  std::vector<std::optional<Vector3d>> fitted(edge.size());
#pragma omp parallel for schedule(dynamic, 16) num_threads(2)
  for (std::ptrdiff_t k = 0; k < n_edge; ++k) {
    const auto e = static_cast<std::size_t>(k);
    fitted[e] =
        corner_point_at(cloud, nbs[e], edge[e], radius_m, exclude_m, sagitta_m, keep_unfitted);
  }
  Points out;
  for (const auto& f : fitted)
    if (f) out.push_back(*f);
  return out;
}

std::vector<Vector3d> edge_directions(const SurfaceCloud& cloud, double radius_m) {
  std::vector<Vector3d> out;
  if (cloud.points.empty()) return out;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(cloud.points));
  std::vector<int> idx;
  std::vector<float> d2;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    if (!cloud.edge[i]) continue;
    const Vector3d& x = cloud.points[i];
    const Vector3d& n = cloud.normals[i];
    const pcl::PointXYZ q(static_cast<float>(x.x()), static_cast<float>(x.y()),
                          static_cast<float>(x.z()));
    if (tree.radiusSearch(q, radius_m, idx, d2) < 5) {
      out.emplace_back(Vector3d::Zero());
      continue;
    }
    // Covariance of the neighbours' normals projected onto the tangent plane.
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
    Vector3d mean = Vector3d::Zero();
    for (int k : idx) mean += P * cloud.normals[static_cast<std::size_t>(k)];
    mean /= static_cast<double>(idx.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int k : idx) {
      const Vector3d v = P * cloud.normals[static_cast<std::size_t>(k)] - mean;
      C += v * v.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    const Vector3d c = es.eigenvectors().col(2);  // principal curvature direction
    const Vector3d d = n.cross(c);
    out.push_back(d.norm() > 1e-9 ? Vector3d(d.normalized()) : Vector3d::Zero());
  }
  return out;
}

}  // namespace tracetwin::core
