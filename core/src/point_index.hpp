// Nearest-neighbour searches over a fixed set of points, many queries at a time. Internal to
// core/src.
//
// The index is FLANN's single kd-tree with 15 points a leaf and exact searches, as
// pcl::KdTreeFLANN builds and searches it, so the neighbours are the ones a KdTreeFLANN gives.
// It differs in how it is asked: FLANN opens an OpenMP region and allocates its result sets on
// every call, which a per-point KdTreeFLANN query pays each time (about 4 us a query on this
// project's 2-core machine, ten times the search itself); here one call searches a whole batch,
// split over `threads`.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <memory>
#include <vector>

#include <flann/flann.hpp>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core::detail {

class PointIndex {
 public:
  PointIndex() = default;
  explicit PointIndex(const Points& points) { build(points); }

  void build(const Points& points) {
    data_.resize(3 * points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      for (int a = 0; a < 3; ++a) data_[3 * i + a] = static_cast<float>(points[i][a]);
    size_ = points.size();
    index_ = std::make_unique<Index>(flann::Matrix<float>(data_.data(), size_, 3),
                                     flann::KDTreeSingleIndexParams(15));
    index_->buildIndex();
  }
  std::size_t size() const { return size_; }

  /// The k nearest points of each query, nearest first: row q of `indices` / `sqr_dists`
  /// (k entries a row; a row of an index with fewer than k points ends in -1 / +inf).
  void knn(const Points& queries, int k, std::vector<int>& indices, std::vector<float>& sqr_dists,
           int threads = 2) const {
    const std::size_t n = queries.size(), kk = static_cast<std::size_t>(k);
    std::vector<float> q(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) q[3 * i + a] = static_cast<float>(queries[i][a]);
    indices.assign(n * kk, -1);
    sqr_dists.assign(n * kk, std::numeric_limits<float>::infinity());
    if (n == 0 || size_ == 0) return;
    // FLANN fills k columns whatever it finds: at most size() are asked of it.
    const std::size_t found = std::min(kk, size_);
    std::vector<int> fi(found == kk ? 0 : n * found);
    std::vector<float> fd(fi.size());
    flann::Matrix<int> mi(found == kk ? indices.data() : fi.data(), n, found);
    flann::Matrix<float> md(found == kk ? sqr_dists.data() : fd.data(), n, found);
    flann::SearchParams params(-1, 0.0f);  // exact, sorted (pcl::KdTreeFLANN's)
    params.cores = threads;
    index_->knnSearch(flann::Matrix<float>(q.data(), n, 3), mi, md, found, params);
    if (found == kk) return;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < found; ++j) {
        indices[i * kk + j] = fi[i * found + j];
        sqr_dists[i * kk + j] = fd[i * found + j];
      }
  }

  /// Every point within `radius` of each query (squared distances beside them), nearest first
  /// when `sorted`, else in the tree's order (pcl::KdTreeFLANN(false)'s).
  void radius(const Points& queries, double radius, bool sorted,
              std::vector<std::vector<int>>& indices, std::vector<std::vector<float>>& sqr_dists,
              int threads = 2) const {
    const std::size_t n = queries.size();
    indices.assign(n, {});
    sqr_dists.assign(n, {});
    if (n == 0 || size_ == 0) return;
    std::vector<float> q(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) q[3 * i + a] = static_cast<float>(queries[i][a]);
    flann::SearchParams params(-1, 0.0f, sorted);
    params.max_neighbors = -1;
    params.cores = threads;
    index_->radiusSearch(flann::Matrix<float>(q.data(), n, 3), indices, sqr_dists,
                         static_cast<float>(radius * radius), params);
  }

 private:
  using Index = flann::Index<flann::L2_Simple<float>>;
  std::vector<float> data_;
  std::size_t size_ = 0;
  std::unique_ptr<Index> index_;
};

}  // namespace tracetwin::core::detail
