#include "wiring.hpp"

namespace tracetwin::tools {

hal::DeviceRegistry make_registry() {
  hal::DeviceRegistry r;
  sim::register_devices(r);
  return r;
}

std::unique_ptr<Devices> make_devices(const LoadedScenario& ls) {
  auto d = std::make_unique<Devices>();
  d->world = d->shared.get_or_create<sim::World>(
      "sim.world", [&] { return sim::make_world(ls.cell, ls.scenario.seed); });
  const auto registry = make_registry();
  d->robot = registry.create_robot(ls.scenario, d->shared);
  d->tracker = registry.create_tracker(ls.scenario, d->shared);
  d->camera = registry.create_camera(ls.scenario, d->shared);
  return d;
}

LoadedScenario load_and_validate(const std::string& file, const std::vector<std::string>& overrides,
                                 const hal::DeviceRegistry& registry) {
  hal::Scenario s = hal::load_scenario(file, overrides);
  LoadedScenario out{s, {}, {}, {}, {}, {}};
  out.cell = sim::load_cell(s.cell);
  out.pipeline = core::load_pipeline_params(s.pipeline);
  out.operator_settings = sim::load_operator_settings(s.operator_);
  out.setup = core::load_pipeline_setup(s.calibration, s.seed);
  out.expect = load_expectations(s.expect);
  registry.validate(s);
  s.diagnostics()->throw_if_any();
  // The model must load and the task curve must exist on the workpiece.
  try {
    sim::make_world(out.cell, s.seed);
  } catch (const std::invalid_argument& e) {
    s.cell.error("task", e.what());
  } catch (const std::exception& e) {
    s.cell.error("model", e.what());
  }
  s.diagnostics()->throw_if_any();
  return out;
}

}  // namespace tracetwin::tools
