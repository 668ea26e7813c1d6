// Depth render time of a 640x480 frame through EGL (REFERENCE.md §2 measured 7–9 ms).
#include <benchmark/benchmark.h>

#include <mujoco/mujoco.h>

#include "tracetwin/sim/depth_renderer.hpp"

static void BM_DepthRender640x480(benchmark::State& state) {
  char err[1000] = "";
  const std::string path = std::string(TRACETWIN_TEST_DATA) + "/plane_box.xml";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  if (!m) {
    state.SkipWithError(err);
    return;
  }
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  {
    tracetwin::sim::DepthRenderer r(m, 640, 480);
    const int cam = mj_name2id(m, mjOBJ_CAMERA, "tilted");
    for (auto _ : state) {
      auto img = r.render(d, cam);
      benchmark::DoNotOptimize(img.depth_m.data());
    }
  }
  mj_deleteData(d);
  mj_deleteModel(m);
}
BENCHMARK(BM_DepthRender640x480)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
