#include "tracetwin/hal/scenario.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace tracetwin::hal {

DeviceConfig read_device(ConfigSection& parent, const std::string& key, const std::string& kind) {
  DeviceConfig d;
  d.kind = kind;
  d.settings = parent.section(key);
  if (!parent.has(key)) {
    parent.error(key, "is required: expected a section with at least `driver: NAME`");
    return d;
  }
  d.driver = d.settings.required_text("driver");
  return d;
}

bool is_scenario_name(const std::string& n) {
  return !n.empty() && n.size() <= 100 && n[0] != '.' &&
         std::all_of(n.begin(), n.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
         });
}

std::string scenario_name_of(const std::string& file, const std::vector<std::string>& overrides) {
  std::string name = std::filesystem::path(file).stem().string();
  try {
    ConfigSection root = ConfigSection::load_file(file, std::make_shared<ConfigDiagnostics>());
    for (const auto& o : overrides) root.apply_override(o);
    name = root.text("name", name);
  } catch (const ConfigError&) {  // unreadable: the file's stem, as the default name is
  }
  return is_scenario_name(name) ? name : "";
}

Scenario load_scenario(const std::string& file, const std::vector<std::string>& overrides) {
  auto diagnostics = std::make_shared<ConfigDiagnostics>();
  return read_scenario(ConfigSection::load_file(file, diagnostics), file, overrides);
}

Scenario parse_scenario(const std::string& text, const std::string& file,
                        const std::vector<std::string>& overrides) {
  auto diagnostics = std::make_shared<ConfigDiagnostics>();
  return read_scenario(ConfigSection::load_string(text, file, diagnostics), file, overrides);
}

Scenario read_scenario(ConfigSection root, const std::string& file,
                       const std::vector<std::string>& overrides) {
  // `include: [FILE, ...]`: YAML overlays (a tune's best.yaml), relative to the scenario, each
  // value set over the scenario's own in order, before the command line's --set.
  for (const auto& inc : root.texts("include", {})) {
    const std::filesystem::path p = std::filesystem::path(inc).is_absolute()
                                        ? std::filesystem::path(inc)
                                        : std::filesystem::path(root.directory()) / inc;
    try {
      for (const auto& a : overlay_assignments(p.string())) root.apply_override(a, p.string());
    } catch (const ConfigError& e) {
      for (const auto& i : e.issues()) root.error("include", i.str());
    }
  }
  for (const auto& o : overrides) root.apply_override(o);

  Scenario s;
  s.file = file;
  s.root = root;
  s.name = root.text("name", std::filesystem::path(file).stem().string());
  // The name becomes a folder under out/: a name, never a path.
  if (!is_scenario_name(s.name))
    root.error("name",
               "expected a name of letters, digits, '_', '-' and '.' (not first), at most 100 "
               "characters: it names the output folder out/<name>; use --out to write elsewhere");
  s.seed = root.unsigned_integer("seed", 1);
  s.description = root.text("description", "");
  s.cell = root.section("cell");
  s.operator_ = root.section("operator");
  s.pipeline = root.section("pipeline");
  s.expect = root.section("expect");
  s.calibration = root.section("calibration");
  ConfigSection devices = root.section("devices");
  if (!root.has("devices")) root.error("devices", "is required: expected tracker, camera, robot");
  s.tracker = read_device(devices, "tracker", "tracker");
  s.camera = read_device(devices, "camera", "camera");
  s.robot = read_device(devices, "robot", "robot");
  devices.finish();
  root.finish();
  return s;
}

}  // namespace tracetwin::hal
