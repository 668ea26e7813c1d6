#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/scenario.hpp"

using tracetwin::hal::ConfigDiagnostics;
using tracetwin::hal::ConfigError;
using tracetwin::hal::ConfigSection;

namespace {
ConfigSection parse(const std::string& text, std::shared_ptr<ConfigDiagnostics>& diag) {
  diag = std::make_shared<ConfigDiagnostics>();
  return ConfigSection::load_string(text, "test.yaml", diag);
}
}  // namespace

TEST(Config, ReadsTypedValuesAndDefaults) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("a: 1.5\nb: 3\nc: true\nname: x\nv: [1, 2, 3]\nsub:\n  k: 2\n", d);
  EXPECT_DOUBLE_EQ(root.number("a", 0.0), 1.5);
  EXPECT_EQ(root.integer("b", 0), 3);
  EXPECT_TRUE(root.boolean("c", false));
  EXPECT_EQ(root.text("name", ""), "x");
  EXPECT_EQ(root.vector3("v", Eigen::Vector3d::Zero()), Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(root.number("missing", 7.0), 7.0);
  auto sub = root.section("sub");
  EXPECT_EQ(sub.integer("k", 0), 2);
  sub.finish();
  root.finish();
  EXPECT_TRUE(d->empty());
}

TEST(Config, PairsHaveTwoNumbersWithinTheirRange) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("ok: [1, -2]\nthree: [1, 2, 3]\nfar: [0, 60]\n", d);
  EXPECT_EQ(root.vector2("ok", Eigen::Vector2d::Zero(), 50.0), Eigen::Vector2d(1, -2));
  EXPECT_EQ(root.vector2("three", Eigen::Vector2d(7, 7), 50.0), Eigen::Vector2d(7, 7));
  EXPECT_EQ(root.vector2("far", Eigen::Vector2d(7, 7), 50.0), Eigen::Vector2d(7, 7));
  EXPECT_EQ(root.vector2("missing", Eigen::Vector2d(3, 4), 50.0), Eigen::Vector2d(3, 4));
  root.finish();
  ASSERT_EQ(d->issues().size(), 2u);
  EXPECT_EQ(d->issues()[0].field, "three");
  EXPECT_NE(d->issues()[0].message.find("2 numbers, got 3"), std::string::npos);
  EXPECT_EQ(d->issues()[1].field, "far");
  EXPECT_NE(d->issues()[1].message.find("within ±50"), std::string::npos);
}

TEST(Config, AListOfScalarsKeepsEachValuesText) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("mixed: [0.25, true, rigid]\nnested: [1, [2]]\nnot_list: 3\n", d);
  EXPECT_EQ(root.texts("mixed", {}), (std::vector<std::string>{"0.25", "true", "rigid"}));
  EXPECT_EQ(root.texts("nested", {"d"}), std::vector<std::string>{"d"});
  EXPECT_EQ(root.texts("not_list", {"d"}), std::vector<std::string>{"d"});
  EXPECT_EQ(root.texts("missing", {"d"}), std::vector<std::string>{"d"});
  root.finish();
  ASSERT_EQ(d->issues().size(), 2u);
  EXPECT_EQ(d->issues()[0].field, "nested[1]");
  EXPECT_EQ(d->issues()[1].field, "not_list");
}

TEST(Config, UnknownKeyNamesFileLineAndField) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("good: 1\nsub:\n  known: 1\n  typo_key: 2\n", d);
  root.number("good", 0);
  auto sub = root.section("sub");
  sub.number("known", 0);
  sub.finish();
  root.finish();
  ASSERT_EQ(d->issues().size(), 1u);
  const auto& i = d->issues()[0];
  EXPECT_EQ(i.file, "test.yaml");
  EXPECT_EQ(i.line, 4);
  EXPECT_EQ(i.column, 3);
  EXPECT_EQ(i.field, "sub.typo_key");
  EXPECT_NE(i.message.find("unknown key 'typo_key'"), std::string::npos);
  EXPECT_NE(i.message.find("known"), std::string::npos) << "lists the expected keys";
  EXPECT_THROW(d->throw_if_any(), ConfigError);
}

TEST(Config, WrongTypeAndRangeAreReportedNotClamped) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("x: abc\ny: 500\nz: -1\nflag: yes please\n", d);
  EXPECT_DOUBLE_EQ(root.number("x", 1.0), 1.0);
  EXPECT_DOUBLE_EQ(root.number("y", 2.0, 0.0, 100.0), 2.0);
  EXPECT_EQ(root.integer("z", 3, 0, 10), 3);
  EXPECT_TRUE(root.boolean("flag", true));
  root.finish();
  ASSERT_EQ(d->issues().size(), 4u);
  EXPECT_EQ(d->issues()[0].line, 1);
  EXPECT_NE(d->issues()[0].message.find("expected a finite number, got 'abc'"), std::string::npos);
  EXPECT_EQ(d->issues()[1].line, 2);
  EXPECT_NE(d->issues()[1].message.find("[0, 100]"), std::string::npos);
  EXPECT_NE(d->issues()[2].message.find("whole number in [0, 10]"), std::string::npos);
  EXPECT_NE(d->issues()[3].message.find("true or false"), std::string::npos);
}

TEST(Config, ReportingAnErrorLeavesTheSectionIntact) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("s:\n  a: 1\n  b: {c: 2}\n", d);
  auto s = root.section("s");
  s.number("a", 0);
  s.error("a", "custom check failed");
  EXPECT_TRUE(s.has("b"));
  auto b = s.section("b");
  EXPECT_EQ(b.integer("c", 0), 2);
  b.finish();
  s.finish();
  ASSERT_EQ(d->issues().size(), 1u);
  EXPECT_EQ(d->issues()[0].line, 2);
}

TEST(Config, SyntaxErrorNamesLine) {
  auto d = std::make_shared<ConfigDiagnostics>();
  try {
    ConfigSection::load_string("a: 1\nb: [1, 2\n", "broken.yaml", d);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_EQ(e.issues()[0].file, "broken.yaml");
    EXPECT_GE(e.issues()[0].line, 2);
  }
}

TEST(Config, MissingFileIsNamed) {
  try {
    ConfigSection::load_file("/nonexistent/tracetwin.yaml", nullptr);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/tracetwin.yaml"), std::string::npos);
  }
}

TEST(Config, ExistingFileChecksThePath) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("model: no_such_model.xml\n", d);
  const std::string p = root.existing_file("model", "");
  ASSERT_EQ(d->issues().size(), 1u);
  EXPECT_NE(d->issues()[0].message.find("file not found"), std::string::npos);
  EXPECT_NE(d->issues()[0].message.find("no_such_model.xml"), std::string::npos);
  EXPECT_EQ(d->issues()[0].line, 1);
  EXPECT_NE(p.find("no_such_model.xml"), std::string::npos);
}

TEST(Config, OverridesReplaceAndAddAndAreValidated) {
  std::shared_ptr<ConfigDiagnostics> d;
  auto root = parse("pipeline:\n  resample_mm: 1.5\n", d);
  root.apply_override("pipeline.resample_mm=1.0");
  root.apply_override("pipeline.new_section.k=3");
  root.apply_override("seed=9");
  auto p = root.section("pipeline");
  EXPECT_DOUBLE_EQ(p.number("resample_mm", 0.0), 1.0);
  auto ns = p.section("new_section");
  EXPECT_EQ(ns.integer("k", 0), 3);
  ns.finish();
  p.finish();
  EXPECT_EQ(root.unsigned_integer("seed", 0), 9u);
  root.finish();
  EXPECT_TRUE(d->empty());

  // An override of a key nobody reads is an unknown key, attributed to --set.
  auto root2 = parse("pipeline:\n  resample_mm: 1.5\n", d);
  root2.apply_override("pipeline.resampel_mm=1.0");
  auto p2 = root2.section("pipeline");
  p2.number("resample_mm", 0.0);
  p2.finish();
  ASSERT_EQ(d->issues().size(), 1u);
  EXPECT_EQ(d->issues()[0].file, "--set");
  EXPECT_EQ(d->issues()[0].field, "pipeline.resampel_mm");

  EXPECT_THROW(root2.apply_override("no_equals_sign"), ConfigError);
  EXPECT_THROW(root2.apply_override("pipeline.resample_mm.deeper=1"), ConfigError);
}

TEST(Scenario, MissingDevicesAndDriversAreReported) {
  const std::string file = std::string(TRACETWIN_TEST_DATA) + "/valid.yaml";
  auto s = tracetwin::hal::load_scenario(file, {"devices.camera.driver=sim"});
  EXPECT_EQ(s.name, "valid");
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.tracker.driver, "sim");
  EXPECT_EQ(s.camera.kind, "camera");
  auto s2 = tracetwin::hal::load_scenario(file, {"seed=123"});
  EXPECT_EQ(s2.seed, 123u);
  auto s3 = tracetwin::hal::load_scenario(file, {"seed=-4"});
  EXPECT_FALSE(s3.diagnostics()->empty());
}

// The error a text is refused with ("" when it loads).
std::string refusal(const std::string& text) {
  std::shared_ptr<ConfigDiagnostics> d;
  try {
    parse(text, d);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, ADuplicateKeyOrSectionNamesBothLines) {
  // yaml-cpp keeps both and a lookup returns one: the second pipeline: was never validated.
  EXPECT_EQ(refusal("pipeline:\n  resample_mm: 1\nseed: 3\npipeline:\n  resample_mm: -5\n"),
            "test.yaml:4:1: pipeline: duplicate key: already given on line 1");
  EXPECT_EQ(refusal("a:\n  k: 1\n  j: 2\n  k: 3\n"),
            "test.yaml:4:3: k: duplicate key: already given on line 2");
}

TEST(Config, AComplexKeyIsAnErrorNamingTheFile) {
  EXPECT_EQ(refusal("? [a, b]\n: 1\n"),
            "test.yaml:1:3: a key must be a plain name, not a list or a mapping");
}

TEST(Config, AScenarioNameIsANameNotAPath) {
  for (const char* bad : {"../x", "a/b", ".hidden", "", "with space"}) {
    try {
      const auto sc = tracetwin::hal::load_scenario(TRACETWIN_TEST_DATA "/valid.yaml",
                                                    {std::string("name=\"") + bad + "\""});
      sc.root.diagnostics()->throw_if_any();
      FAIL() << "name '" << bad << "' accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("name: expected a name"), std::string::npos) << e.what();
    }
  }
}

TEST(Config, AnIncludedOverlaySetsItsValuesAndIsNamedInErrors) {
  // A scenario's include: (a tune's best.yaml) sets its values over the scenario's own, before
  // the command line's --set; a key it gets wrong is reported against the overlay's file.
  const auto dir =
      std::filesystem::temp_directory_path() / ("tt_include_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "best.yaml") << "pipeline:\n  fusion:\n    alpha: 0.5\n    radius_mm: 30\n";
  std::ofstream(dir / "bad.yaml") << "pipeline:\n  fusion:\n    alfa: 0.5\n";
  const std::string text =
      "include: [best.yaml]\ndevices: {tracker: {driver: sim}, camera: {driver: sim}, robot: "
      "{driver: sim}}\npipeline:\n  fusion:\n    alpha: 0.25\n";
  auto sc = tracetwin::hal::parse_scenario(text, (dir / "s.yaml").string(),
                                           {"pipeline.fusion.radius_mm=12"});
  auto fusion = sc.pipeline.section("fusion");
  EXPECT_DOUBLE_EQ(fusion.number("alpha", 0.0), 0.5);       // the overlay over the file
  EXPECT_DOUBLE_EQ(fusion.number("radius_mm", 0.0), 12.0);  // --set over the overlay
  fusion.finish();
  EXPECT_TRUE(sc.root.diagnostics()->empty());

  const std::string bad =
      "include: [bad.yaml, missing.yaml]\ndevices: {tracker: {driver: sim}, camera: {driver: "
      "sim}, robot: {driver: sim}}\n";
  auto sb = tracetwin::hal::parse_scenario(bad, (dir / "b.yaml").string(), {});
  auto f2 = sb.pipeline.section("fusion");
  f2.finish();
  sb.pipeline.finish();
  const auto& issues = sb.root.diagnostics()->issues();
  ASSERT_EQ(issues.size(), 2u);
  EXPECT_EQ(issues[0].field, "include");
  EXPECT_NE(issues[0].message.find("missing.yaml: cannot open"), std::string::npos)
      << issues[0].message;
  EXPECT_EQ(issues[1].file, (dir / "bad.yaml").string());
  EXPECT_EQ(issues[1].field, "pipeline.fusion.alfa");
  std::filesystem::remove_all(dir);
}
