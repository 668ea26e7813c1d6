#include "wiring.hpp"

#include "tracetwin/drivers/register.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/sim/mixed_tracker.hpp"
#include "tracetwin/sim/sim_tracker.hpp"

namespace tracetwin::tools {

namespace {
// `driver: mixed`: a person at a real tracker (`real:`, any tracker driver but the twin's),
// the robot's bodies seen by the twin's tracker (`twin:`, driver sim's keys).
void add_mixed_tracker(hal::DeviceRegistry& r) {
  const auto parts = std::make_shared<const hal::DeviceRegistry>(r);
  auto real_of = [parts](hal::ConfigSection& s) {
    hal::DeviceConfig real = hal::read_device(s, "real", "tracker");
    if (real.driver == "sim" || real.driver == "mixed") {
      std::string known;
      for (const auto& d : parts->tracker_drivers())
        if (d != "sim") known += (known.empty() ? "" : ", ") + d;
      real.settings.error("driver", "expected a real tracker's driver (" + known +
                                        "): the twin's own tracker is `twin:`");
      real.driver.clear();
    }
    return real;
  };
  r.add_tracker(
      "mixed",
      {"the bodies a real tracker streams (a person's pen, the work) in the twin's tracker",
       [parts, real_of](hal::ConfigSection s, const hal::Scenario& scenario) {
         sim::load_tracker_settings(s.section("twin"));
         const hal::DeviceConfig real = real_of(s);
         if (!real.driver.empty()) parts->validate_tracker(scenario, real);
         s.finish();
       },
       [parts, real_of](const hal::DeviceContext& c) -> std::unique_ptr<hal::Tracker> {
         hal::ConfigSection s = c.device.settings;
         const auto world = sim::shared_world(c);
         auto twin = std::make_unique<sim::SimTracker>(
             world, sim::load_tracker_settings(s.section("twin")));
         const hal::DeviceConfig real = real_of(s);
         if (real.driver.empty())
           throw std::runtime_error(c.scenario.file + ": " + s.path() +
                                    ".real.driver: expected a real tracker");
         return std::make_unique<sim::MixedTracker>(
             world, std::move(twin), parts->create_tracker(c.scenario, real, c.shared));
       }});
}
}  // namespace

hal::DeviceRegistry make_registry() {
  hal::DeviceRegistry r;
  sim::register_devices(r);
  drivers::register_devices(r);
  add_mixed_tracker(r);
  return r;
}

bool person_demonstrates(const hal::Scenario& s) {
  return s.tracker.driver == "mixed";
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
  d->made_tracker = d->tracker.get();
  if (wrap.tracker) d->tracker = wrap.tracker(std::move(d->tracker));
  if (wrap.camera) d->camera = wrap.camera(std::move(d->camera));
  return d;
}

namespace {
// A given path's waypoints must lie within the arm's reach where the cell places the work body:
// a flange target farther from the shoulder than the links reach fails in every configuration.
// (Joint limits depend on the configuration and are checked by the program stage.)
void check_given_path_reach(const sim::World& world, const core::PipelineSetup& setup,
                            hal::ConfigSection& calibration) {
  if (setup.given_path.empty()) return;
  const Eigen::Isometry3d T_world_work = world.body_pose(world.body_id("work"));
  const Eigen::Isometry3d T_base_world = world.site_pose(world.site_id("base")).inverse();
  const hal::SerialChain chain = hal::ia20_nominal();
  const Eigen::VectorXd seed = Eigen::VectorXd::Zero(chain.dof());
  for (std::size_t k = 0; k < setup.given_path.size(); ++k) {
    const Eigen::Isometry3d flange =
        T_base_world * T_world_work * setup.given_path[k] * setup.T_flange_tcp.inverse();
    const hal::IkSolution ik = chain.inverse(flange, seed, hal::IkOptions{});
    if (!ik.ok && ik.error.rfind("beyond reach", 0) == 0)
      calibration.error("given_path", "waypoint " + std::to_string(k) +
                                          " cannot be reached where the cell places the work "
                                          "body: " +
                                          ik.error);
  }
}
}  // namespace

LoadedScenario load_and_validate(const std::string& file, const std::vector<std::string>& overrides,
                                 const hal::DeviceRegistry& registry) {
  hal::Scenario s = hal::load_scenario(file, overrides);
  LoadedScenario out{s, {}, {}, {}, {}, {}, false, overrides};
  out.twin = s.tracker.driver == "sim" || person_demonstrates(s) || s.camera.driver == "sim" ||
             s.robot.driver == "sim";
  const bool has_cell = out.twin || s.root.has("cell");
  if (has_cell) out.cell = sim::load_cell(s.cell);
  if (person_demonstrates(s) && out.cell.T_world_work_moved)
    s.cell.error("work_pose_after_programming",
                 "a person at a real tracker moves the real work (the twin's follows the tracked "
                 "one): remove it");
  out.pipeline = core::load_pipeline_params(s.pipeline);
  out.operator_settings = sim::load_operator_settings(s.operator_);
  out.setup = core::load_pipeline_setup(s.calibration, s.seed);
  out.expect = load_expectations(s.expect);
  registry.validate(s);
  s.diagnostics()->throw_if_any();
  if (!has_cell) return out;
  // The model must load and the task curve must exist on the workpiece.
  try {
    const auto world = sim::make_world(out.cell, s.seed);
    check_given_path_reach(*world, out.setup, s.calibration);
  } catch (const std::invalid_argument& e) {
    s.cell.error("task", e.what());
  } catch (const std::exception& e) {
    s.cell.error("model", e.what());
  }
  s.diagnostics()->throw_if_any();
  return out;
}

}  // namespace tracetwin::tools
