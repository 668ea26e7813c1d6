// The cloud chain on a full 640x480 frame (307 200 points: a plane with a box on it, Kinect-like
// noise), cropped to a 20 cm path: crop, radius and statistical outlier removal, MLS normals,
// curvature and edges. Each reports `thesis_ratio`: the thesis's ≈ 30 s for its processing of a
// scan and a path (§8.2) over this run's time per iteration (the pipeline's compute target of
// 0.3 s on the default scenario is a ratio of 100).
#include <benchmark/benchmark.h>

#include <chrono>
#include <random>

#include <pcl/kdtree/kdtree_flann.h>

#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/fusion.hpp"
#include "tracetwin/core/registration.hpp"
#include "tracetwin/core/target_frames.hpp"
// core's internal neighbour search (core/src), beside PCL's
#include "pcl_points.hpp"
#include "point_index.hpp"

using namespace tracetwin;

namespace {
core::Points frame_640x480(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1e-3);
  core::Points cloud;
  cloud.reserve(640 * 480);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const double x = (u - 319.5) / 580.0 * 0.65, y = (v - 239.5) / 580.0 * 0.65;
      const bool on_box = std::abs(x) < 0.125 && std::abs(y) < 0.06;
      cloud.emplace_back(x, y, (on_box ? 0.08 : 0.0) + n(rng));
    }
  return cloud;
}
}  // namespace

static void BM_CloudChain640x480(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const core::Points cloud = frame_640x480(rng);
  core::Points path;
  for (double x = -0.1; x <= 0.1; x += 1.5e-3) path.emplace_back(x, -0.06, 0.08);
  std::size_t kept = 0;
  for (auto _ : state) {
    const auto c =
        core::process_cloud(cloud, Eigen::Vector3d(0, 0, 0.65), path, core::CloudParams{});
    kept = c.points.size();
  }
  state.counters["points_in"] = static_cast<double>(cloud.size());
  state.counters["points_out"] = static_cast<double>(kept);
  state.counters["thesis_ratio"] = benchmark::Counter(
      30.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CloudChain640x480)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The fusion of a 20 cm path with that frame: the cloud chain, corner points, ICP of the
// path to them, surface-assisted reconstruction, path normals and contact frames.
static void BM_Fusion20cm(benchmark::State& state) {
  std::mt19937_64 rng(2);
  const core::Points cloud = frame_640x480(rng);
  std::normal_distribution<double> n(0.0, 0.7e-3);
  core::Points path;
  for (double x = -0.1; x <= 0.1; x += 1.5e-3)
    path.emplace_back(x + n(rng), -0.06 + 0.002 + n(rng), 0.08 + 0.001 + n(rng));
  std::size_t frames = 0;
  for (auto _ : state) {
    const core::CloudParams cp;
    const auto c = core::process_cloud(cloud, Eigen::Vector3d(0, 0, 0.65), path, cp);
    const auto edges = core::corner_points(c, cp.corner_radius_m);
    const auto reg = core::register_path(path, edges, core::RegistrationParams{});
    core::Points aligned;
    for (const auto& p : path) aligned.push_back(reg.T * p);
    const auto rec = core::reconstruct_with_surface(aligned, edges, c.points, {});
    const auto normals = core::path_normals(rec, c, 5e-3, Eigen::Vector3d::UnitZ());
    frames = core::contact_frames(rec, normals).size();
  }
  state.counters["path_points"] = static_cast<double>(path.size());
  state.counters["frames"] = static_cast<double>(frames);
  state.counters["thesis_ratio"] = benchmark::Counter(
      30.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Fusion20cm)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// Corner points along a straight edge whose two faces a tilted view saw (the top and the
// front face of a box, 1 mm noise, 1 mm spacing, 30 cm of edge): the cloud chain once, then
// each edge point's two face planes and their intersection, per iteration. `thesis_ratio` as
// above.
static void BM_CornerPoints30cm(benchmark::State& state) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1e-3);
  core::Points cloud, path;
  for (double x = -0.15; x <= 0.15; x += 1e-3) {
    for (double y = -0.06; y <= 0.0; y += 1e-3) cloud.emplace_back(x, y, n(rng));
    for (double z = -0.08; z < 0.0; z += 1e-3) cloud.emplace_back(x, n(rng), z);
  }
  for (double x = -0.14; x <= 0.14; x += 1.5e-3) path.emplace_back(x, 0.0, 0.0);
  const core::CloudParams cp;
  const auto c = core::process_cloud(cloud, Eigen::Vector3d(0, 0.4, 0.4), path, cp);
  std::size_t corners = 0;
  for (auto _ : state) corners = core::corner_points(c, cp.corner_radius_m).size();
  state.counters["cloud_points"] = static_cast<double>(c.points.size());
  state.counters["corner_points"] = static_cast<double>(corners);
  state.counters["thesis_ratio"] = benchmark::Counter(
      30.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CornerPoints30cm)->Unit(benchmark::kMillisecond)->UseRealTime();

// The neighbour search the hand-eye fit and the cloud stage make: 135 000 nearest-neighbour
// queries into one view of 18 000 points, asked one at a time of pcl::KdTreeFLANN on both cores
// (as the stages did) and in one batch of core's PointIndex; `batched_speedup` is the first's
// time over the second's, measured in the same iteration (the same neighbours: test_point_index).
static void BM_NeighbourSearch(benchmark::State& state) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::normal_distribution<double> n(0.0, 1e-3);
  core::Points view, queries;
  for (int i = 0; i < 18000; ++i) view.emplace_back(u(rng), u(rng), 0.55 + n(rng));
  for (int i = 0; i < 135000; ++i) queries.emplace_back(u(rng), u(rng), 0.55 + n(rng));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(core::detail::to_pcl(view));
  const core::detail::PointIndex index(view);
  double per_point_s = 0.0, batched_s = 0.0;
  for (auto _ : state) {
    std::vector<int> found(queries.size());
    const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(dynamic, 64) num_threads(2)
    for (std::size_t i = 0; i < queries.size(); ++i) {
      std::vector<int> idx(1);
      std::vector<float> d2(1);
      tree.nearestKSearch(core::detail::to_pcl_point(queries[i]), 1, idx, d2);
      found[i] = idx[0];
    }
    const auto t1 = std::chrono::steady_clock::now();
    std::vector<int> idx;
    std::vector<float> d2;
    index.knn(queries, 1, idx, d2);
    const auto t2 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(found.data());
    benchmark::DoNotOptimize(idx.data());
    per_point_s += std::chrono::duration<double>(t1 - t0).count();
    batched_s += std::chrono::duration<double>(t2 - t1).count();
  }
  state.counters["batched_speedup"] = per_point_s / batched_s;
}
BENCHMARK(BM_NeighbourSearch)->Unit(benchmark::kMillisecond)->Iterations(5)->UseRealTime();

BENCHMARK_MAIN();
