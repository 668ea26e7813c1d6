#include "tracetwin/core/params.hpp"

namespace tracetwin::core {

PipelineParams load_pipeline_params(hal::ConfigSection s) {
  PipelineParams p;
  p.resample.spacing_m = 1e-3 * s.number("resample_mm", 1e3 * p.resample.spacing_m, 0.05, 50.0);
  s.finish();
  return p;
}

}  // namespace tracetwin::core
