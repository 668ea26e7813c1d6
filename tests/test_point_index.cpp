// core's batch neighbour search (core/src/point_index.hpp) against pcl::KdTreeFLANN, which the
// stages called point by point before: the same neighbours, in the same order, for k-nearest
// and radius searches, sorted and in the tree's order, on both cores and on one.
#include <random>

#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include "pcl_points.hpp"
#include "point_index.hpp"

using tracetwin::core::Points;
using tracetwin::core::detail::PointIndex;
using tracetwin::core::detail::to_pcl;
using tracetwin::core::detail::to_pcl_point;

namespace {
// A noisy, partly folded surface sampled like a scan: duplicates and near-ties included.
Points surface(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::normal_distribution<double> e(0.0, 0.5e-3);
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(g), y = u(g);
    p.emplace_back(x, y, (x > 0.0 ? 0.3 * x : 0.0) + e(g));
    if (i % 97 == 0) p.push_back(p.back());  // an exact duplicate
  }
  return p;
}
}  // namespace

TEST(PointIndex, FindsTheNearestNeighboursKdTreeFlannFinds) {
  const Points p = surface(5000, 1), q = surface(800, 2);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl(p));
  const PointIndex index(p);
  for (const int threads : {1, 2}) {
    for (const int k : {1, 24}) {
      std::vector<int> nb;
      std::vector<float> nd;
      index.knn(q, k, nb, nd, threads);
      ASSERT_EQ(nb.size(), q.size() * static_cast<std::size_t>(k));
      std::vector<int> want;
      std::vector<float> want_d;
      for (std::size_t i = 0; i < q.size(); ++i) {
        ASSERT_EQ(tree.nearestKSearch(to_pcl_point(q[i]), k, want, want_d), k);
        for (int j = 0; j < k; ++j) {
          const std::size_t at = i * static_cast<std::size_t>(k) + static_cast<std::size_t>(j);
          EXPECT_EQ(nb[at], want[static_cast<std::size_t>(j)]) << "query " << i << " rank " << j;
          EXPECT_EQ(nd[at], want_d[static_cast<std::size_t>(j)]);
        }
      }
    }
  }
}

TEST(PointIndex, FindsThePointsWithinARadiusKdTreeFlannFinds) {
  const Points p = surface(5000, 3), q = surface(800, 4);
  for (const bool sorted : {true, false}) {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree(sorted);
    tree.setInputCloud(to_pcl(p));
    const PointIndex index(p);
    std::vector<std::vector<int>> nb;
    std::vector<std::vector<float>> nd;
    index.radius(q, 6e-3, sorted, nb, nd, 2);
    ASSERT_EQ(nb.size(), q.size());
    std::size_t found = 0;
    std::vector<int> want;
    std::vector<float> want_d;
    for (std::size_t i = 0; i < q.size(); ++i) {
      tree.radiusSearch(to_pcl_point(q[i]), 6e-3, want, want_d);
      EXPECT_EQ(nb[i], want) << "query " << i << (sorted ? " sorted" : " unsorted");
      EXPECT_EQ(nd[i], want_d);
      found += want.size();
    }
    EXPECT_GT(found, 10 * q.size());  // neighbourhoods of many points, not empty ones
  }
}

TEST(PointIndex, AskedForMoreNeighboursThanItHoldsEndsTheRowsInMinusOne) {
  const Points p = {{0, 0, 0}, {1e-3, 0, 0}, {0, 2e-3, 0}};
  std::vector<int> nb;
  std::vector<float> nd;
  PointIndex(p).knn({{0, 0, 1e-3}, {5e-3, 0, 0}}, 4, nb, nd);
  ASSERT_EQ(nb.size(), 8u);
  for (const std::size_t row : {0u, 4u}) {
    EXPECT_GE(nb[row + 2], 0);  // three points, all found
    EXPECT_EQ(nb[row + 3], -1);
  }
}
