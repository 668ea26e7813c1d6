#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "tracetwin/core/params.hpp"
#include "tracetwin/core/pipeline.hpp"

using namespace tracetwin;

TEST(PipelineParams, ReadsMillimetresIntoMetres) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string("pipeline:\n  resample_mm: 2.5\n", "p.yaml", d);
  const auto p = core::load_pipeline_params(root.section("pipeline"));
  EXPECT_DOUBLE_EQ(p.resample.spacing_m, 2.5e-3);
  EXPECT_TRUE(d->empty());
}

TEST(PipelineParams, DefaultsAndRangeErrors) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string("pipeline:\n  resample_mm: 0\n", "p.yaml", d);
  const auto p = core::load_pipeline_params(root.section("pipeline"));
  EXPECT_DOUBLE_EQ(p.resample.spacing_m, 1.5e-3);
  ASSERT_EQ(d->issues().size(), 1u);
  EXPECT_EQ(d->issues()[0].field, "pipeline.resample_mm");
}

// Every listed parameter, set in a file to a value other than its default, is read back as
// that value: the list `tracetwin params` and the report print is the one the reader uses.
TEST(PipelineParams, EveryListedKeyIsReadFromTheFile) {
  const auto defaults = core::pipeline_param_entries();
  ASSERT_GT(defaults.size(), 80u);
  std::map<std::string, std::string> yaml;  // section -> its lines
  std::vector<std::string> want;
  for (const auto& e : defaults) {
    std::string value;
    switch (e.type) {
      case core::ParamEntry::Type::Boolean:
        value = e.flag ? "false" : "true";
        break;
      case core::ParamEntry::Type::Choice:
        value = e.choices.back() == e.text ? e.choices.front() : e.choices.back();
        break;
      case core::ParamEntry::Type::Integer:
        value = std::to_string(static_cast<long long>(e.number) == static_cast<long long>(e.max)
                                   ? static_cast<long long>(e.min)
                                   : static_cast<long long>(e.max));
        break;
      case core::ParamEntry::Type::Number: {
        // A value inside the range, away from the default; min_standoff stays below max.
        double v = e.min + 0.375 * (e.max - e.min);
        if (e.key == "scan.min_standoff_mm") v = e.min;
        if (e.key == "scan.max_standoff_mm") v = e.max;
        if (std::abs(v - e.number) < 1e-9) v = e.min + 0.625 * (e.max - e.min);
        std::ostringstream o;
        o.precision(17);
        o << v;
        value = o.str();
        break;
      }
      default:
        ADD_FAILURE() << e.key << ": a pipeline parameter of a calibration's type";
    }
    const auto dot = e.key.find('.');
    const std::string section = dot == std::string::npos ? "" : e.key.substr(0, dot);
    const std::string key = dot == std::string::npos ? e.key : e.key.substr(dot + 1);
    yaml[section] += (section.empty() ? "  " : "    ") + key + ": " + value + "\n";
    want.push_back(value);
  }
  std::string text = "pipeline:\n" + yaml[""];
  for (const auto& [section, lines] : yaml)
    if (!section.empty()) text += "  " + section + ":\n" + lines;
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string(text, "all.yaml", d);
  const auto read = core::pipeline_param_entries(core::load_pipeline_params(root.section("pipeline")));
  for (const auto& issue : d->issues()) ADD_FAILURE() << issue.str();
  ASSERT_EQ(read.size(), defaults.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    const auto& e = read[i];
    SCOPED_TRACE(e.key + " = " + want[i]);
    switch (e.type) {
      case core::ParamEntry::Type::Boolean:
        EXPECT_EQ(e.flag ? "true" : "false", want[i]);
        break;
      case core::ParamEntry::Type::Choice:
        EXPECT_EQ(e.text, want[i]);
        break;
      default:
        EXPECT_FALSE(e.automatic);
        EXPECT_NEAR(e.number, std::stod(want[i]), 1e-9 * (1.0 + std::abs(e.number)));
        EXPECT_NE(e.number, defaults[i].number);
    }
  }
}

// The pixel-footprint voxel is listed as automatic until a file sets it.
TEST(PipelineParams, TheVoxelIsAutomaticUntilSet) {
  auto find = [](const std::vector<core::ParamEntry>& v) {
    for (const auto& e : v)
      if (e.key == "cloud.voxel_mm") return e;
    return core::ParamEntry{};
  };
  EXPECT_TRUE(find(core::pipeline_param_entries()).automatic);
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root =
      hal::ConfigSection::load_string("pipeline:\n  cloud:\n    voxel_mm: 0\n", "v.yaml", d);
  const auto e = find(core::pipeline_param_entries(core::load_pipeline_params(root.section("pipeline"))));
  EXPECT_FALSE(e.automatic);
  EXPECT_EQ(e.number, 0.0);
}

// The same for `calibration:`: every listed key but the files and the given path's waypoints
// (their own tests read real ones), set away from its default, is read back as set, and the
// list nests as the file does (scanner.hand_eye.tilt_deg).
TEST(CalibrationParams, EveryListedKeyIsReadFromTheFile) {
  using Type = core::ParamEntry::Type;
  const auto defaults = core::calibration_param_entries();
  ASSERT_GT(defaults.size(), 30u);
  std::map<std::string, std::map<std::string, std::string>> tree;  // parent path -> key: value
  std::map<std::string, std::string> want;
  for (const auto& e : defaults) {
    // A given_path section needs its waypoints (CLI tests give them).
    if (e.key.rfind("given_path.", 0) == 0) continue;
    std::string value;
    switch (e.type) {
      case Type::File:
      case Type::Poses:
        continue;
      case Type::Boolean:
        value = e.flag ? "false" : "true";
        break;
      case Type::Choice:
        value = e.choices.back() == e.text ? e.choices.front() : e.choices.back();
        break;
      case Type::Text:
        value = e.text + "_2";
        break;
      case Type::Vector:
        value = "[1.5, -2, 3.25]";
        break;
      case Type::Integer:
        value = std::to_string(static_cast<long long>(e.min) + 1);
        break;
      case Type::Number: {
        double v = e.min + 0.375 * (e.max - e.min);
        if (std::abs(v - e.number) < 1e-9) v = e.min + 0.625 * (e.max - e.min);
        std::ostringstream o;
        o.precision(17);
        o << v;
        value = o.str();
        break;
      }
    }
    const auto dot = e.key.rfind('.');
    tree[dot == std::string::npos ? "" : e.key.substr(0, dot)]
        [dot == std::string::npos ? e.key : e.key.substr(dot + 1)] = value;
    want[e.key] = value;
  }
  // Nested YAML: each parent path's keys under it, indented by its depth.
  std::function<std::string(const std::string&, int)> write = [&](const std::string& at,
                                                                  int depth) {
    std::string out;
    const std::string pad(2 * depth, ' ');
    for (const auto& [key, value] : tree[at]) out += pad + key + ": " + value + "\n";
    std::vector<std::string> children;
    for (const auto& [path, _] : tree) {
      const std::string prefix = at.empty() ? "" : at + ".";
      if (path.empty() || path == at || path.rfind(prefix, 0) != 0) continue;
      if (path.find('.', prefix.size()) == std::string::npos) children.push_back(path);
    }
    for (const auto& c : children)
      out += pad + c.substr(at.empty() ? 0 : at.size() + 1) + ":\n" + write(c, depth + 1);
    return out;
  };
  const std::string text = "calibration:\n" + write("", 1);
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string(text, "all.yaml", d);
  const auto setup = core::load_pipeline_setup(root.section("calibration"), 1);
  for (const auto& issue : d->issues()) ADD_FAILURE() << issue.str() << "\n" << text;
  const auto read = core::calibration_param_entries(setup);
  ASSERT_EQ(read.size(), defaults.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    const auto& e = read[i];
    if (!want.count(e.key)) continue;
    SCOPED_TRACE(e.key + " = " + want[e.key]);
    switch (e.type) {
      case Type::Boolean:
        EXPECT_EQ(e.flag ? "true" : "false", want[e.key]);
        break;
      case Type::Choice:
      case Type::Text:
        EXPECT_EQ(e.text, want[e.key]);
        break;
      case Type::Vector:
        ASSERT_EQ(e.values.size(), 3u);
        EXPECT_FALSE(e.automatic);
        // An rpy vector comes back as the rotation's own angles (the same ones here).
        EXPECT_NEAR(e.values[0], 1.5, 1e-9);
        EXPECT_NEAR(e.values[1], -2.0, 1e-9);
        EXPECT_NEAR(e.values[2], 3.25, 1e-9);
        break;
      default:
        EXPECT_NEAR(e.number, std::stod(want[e.key]), 1e-9 * (1.0 + std::abs(e.number)));
        EXPECT_NE(e.number, defaults[i].number);
    }
  }
  // What the reader made of them (a few, in SI units).
  EXPECT_TRUE(setup.tool_tcp_given);
  ASSERT_TRUE(setup.pen_tip_offset);
  EXPECT_NEAR(setup.pen_tip_offset->z(), 3.25e-3, 1e-12);
  EXPECT_NEAR(setup.scanner.T_body_scanner.translation().x(), 1.5e-3, 1e-12);
}

// A scanner calibration file and a mount in the scenario are refused, naming the key.
TEST(CalibrationParams, AScannerFileAndAMountAreRefused) {
  const std::string dir = testing::TempDir();
  std::ofstream(dir + "/scanner_calibration.yaml") << "body: scanner\n";
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string(
      "calibration:\n  scanner:\n    file: scanner_calibration.yaml\n"
      "    body_scanner_xyz_mm: [1, 2, 3]\n",
      dir + "/scenario.yaml", d);
  try {
    core::load_pipeline_setup(root.section("calibration"), 1);
  } catch (const std::exception&) {
  }
  bool named = false;
  for (const auto& issue : d->issues())
    named = named || (issue.field == "calibration.scanner.file" &&
                      issue.message.find("keep one") != std::string::npos);
  EXPECT_TRUE(named);
}
