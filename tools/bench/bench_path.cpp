// Path stages: the smoother on 10^5 samples and reconstruction of 10^3 points (issue targets).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "tracetwin/core/kalman.hpp"
#include "tracetwin/core/path.hpp"

using namespace tracetwin;

static void BM_Smoother(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<core::TipSample> s(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / 120.0;
    s[k].time_s = t;
    s[k].valid = k % 97 != 0;
    s[k].position = Eigen::Vector3d(0.05 * std::cos(0.5 * t), 0.05 * std::sin(0.5 * t), 0.8) +
                    0.1e-3 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  for (auto _ : state) {
    auto f = core::smooth_path(s, core::FilterParams{});
    benchmark::DoNotOptimize(f.positions.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_Smoother)->Arg(100000)->Unit(benchmark::kMillisecond);

static void BM_Reconstruct(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0.0, 1.0);
  core::Points p;
  for (std::size_t i = 0; i < n; ++i) {  // 1.5 mm spacing along a gentle S-curve
    const double x = 1.5e-3 * static_cast<double>(i);
    p.emplace_back(x, 0.02 * std::sin(x / 0.1), 0.0);
    p.back() += 0.3e-3 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  std::vector<core::Segment> segs(1);
  segs[0].last = n - 1;
  segs[0].kind = core::SegmentClass::Curved;
  for (auto _ : state) {
    auto r = core::reconstruct_path(p, segs, core::ReconstructParams{});
    benchmark::DoNotOptimize(r.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_Reconstruct)->Arg(1000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
