#include "wiring.hpp"

#include "tracetwin/drivers/register.hpp"

namespace tracetwin::tools {

hal::DeviceRegistry make_registry() {
  hal::DeviceRegistry r;
  sim::register_devices(r);
  drivers::register_devices(r);
  return r;
}

std::unique_ptr<Devices> make_devices(const LoadedScenario& ls, const DeviceWrappers& wrap) {
  auto d = std::make_unique<Devices>();
  if (ls.twin) {
    d->world = d->shared.get_or_create<sim::World>(
        "sim.world", [&] { return sim::make_world(ls.cell, ls.scenario.seed); });
  }
  const auto registry = make_registry();
  d->robot = registry.create_robot(ls.scenario, d->shared);
  d->tracker = registry.create_tracker(ls.scenario, d->shared);
  d->camera = registry.create_camera(ls.scenario, d->shared);
  if (wrap.robot) d->robot = wrap.robot(std::move(d->robot));
  if (wrap.tracker) d->tracker = wrap.tracker(std::move(d->tracker));
  if (wrap.camera) d->camera = wrap.camera(std::move(d->camera));
  return d;
}

LoadedScenario load_and_validate(const std::string& file, const std::vector<std::string>& overrides,
                                 const hal::DeviceRegistry& registry) {
  hal::Scenario s = hal::load_scenario(file, overrides);
  LoadedScenario out{s, {}, {}, {}, {}, {}, false, overrides};
  out.twin = s.tracker.driver == "sim" || s.camera.driver == "sim" || s.robot.driver == "sim";
  const bool has_cell = out.twin || s.root.has("cell");
  if (has_cell) out.cell = sim::load_cell(s.cell);
  out.pipeline = core::load_pipeline_params(s.pipeline);
  out.operator_settings = sim::load_operator_settings(s.operator_);
  out.setup = core::load_pipeline_setup(s.calibration, s.seed);
  out.expect = load_expectations(s.expect);
  registry.validate(s);
  s.diagnostics()->throw_if_any();
  if (!has_cell) return out;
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
