// The top level of a scenario (sim) or hardware config (real cell) file.
// Each layer reads its own section: sim/ the `cell` and `operator` sections and the "sim"
// drivers' settings, core/ the `pipeline` section, the evaluator the `expect` section.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tracetwin/hal/config.hpp"

namespace tracetwin::hal {

/// One device of a scenario: which driver, and that driver's settings.
struct DeviceConfig {
  std::string kind;        ///< "tracker", "camera" or "robot"
  std::string driver;      ///< registry name: "sim", "replay", "natnet", ...
  ConfigSection settings;  ///< the device section; the driver reads the keys besides `driver`
};

struct Scenario {
  std::string file;         ///< the scenario file as given
  std::string name;         ///< `name:`, defaults to the file's stem
  std::uint64_t seed = 1;   ///< `seed:`; every random draw derives from it
  std::string description;  ///< `description:`, free text
  ConfigSection root;
  ConfigSection cell;         ///< `cell:` (sim only): model, workpiece, ...
  ConfigSection operator_;    ///< `operator:` (sim only): the demonstrating hand
  ConfigSection pipeline;     ///< `pipeline:`: parameters of the core stages
  ConfigSection expect;       ///< `expect:`: bounds the report must meet
  ConfigSection calibration;  ///< `calibration:`: the cell's calibrations (core::PipelineSetup)
  DeviceConfig tracker;
  DeviceConfig camera;
  DeviceConfig robot;

  std::shared_ptr<ConfigDiagnostics> diagnostics() const { return root.diagnostics(); }
};

/// A scenario name names its output folder: letters, digits, '_', '-' and '.' (not first), at
/// most 100 characters.
bool is_scenario_name(const std::string& name);
/// The name a scenario file gives itself (its `name:` with the overrides, else its stem), as
/// far as the file can be read; "" when that is not a valid name. For finding the output
/// folder of a scenario that does not load.
std::string scenario_name_of(const std::string& file, const std::vector<std::string>& overrides);

/// Loads the top level of `file` with command-line overrides ("a.b=v") applied first.
/// Problems in the top level are collected in the returned scenario's diagnostics; a file
/// that cannot be read or parsed, or a malformed override, throws ConfigError.
Scenario load_scenario(const std::string& file, const std::vector<std::string>& overrides = {});
/// As load_scenario, from the file's text (`file` names it in messages and resolves paths).
Scenario parse_scenario(const std::string& text, const std::string& file,
                        const std::vector<std::string>& overrides = {});
/// The device section `key` of `parent` (its `driver:` read; a missing section or driver is an
/// issue at `parent`): `devices.tracker`, or one nested in another driver's section.
DeviceConfig read_device(ConfigSection& parent, const std::string& key, const std::string& kind);
/// The scenario's top level from a loaded root section.
Scenario read_scenario(ConfigSection root, const std::string& file,
                       const std::vector<std::string>& overrides);

}  // namespace tracetwin::hal
