// The report's parts: its parameters and `tracetwin params` from one list, its JSON text, its
// error figures.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <cmath>
#include <limits>
#include <set>

#include "evaluate.hpp"
#include "json_text.hpp"
#include "parameters.hpp"

using namespace tracetwin;

namespace {
void flatten(const nlohmann::ordered_json& j, const std::string& prefix, std::set<std::string>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.value().is_object())
      flatten(it.value(), prefix + it.key() + ".", out);
    else
      out.insert(prefix + it.key());
  }
}
}  // namespace

// Every key `tracetwin params` lists is in the report, with the value the run used, nested as
// in the scenario file (pipeline:, calibration:), and the report holds no other key.
TEST(ReportParameters, TheReportListsEveryParameterWithItsValue) {
  core::PipelineParams p;
  p.fusion.alpha = 0.6;
  p.scan.merge_max_pair_m = 7e-3;
  core::PipelineSetup s;
  s.hand_eye.azimuths = 4;
  const auto j = tools::parameters_json(p, s);
  std::set<std::string> reported, listed;
  flatten(j, "", reported);
  for (const auto& e : nlohmann::json::parse(tools::params_json_text(p, s)))
    listed.insert(e["key"].get<std::string>());
  EXPECT_EQ(reported, listed);
  EXPECT_GT(listed.count("calibration.scanner.hand_eye.azimuths"), 0u);
  EXPECT_DOUBLE_EQ(j["pipeline"]["fusion"]["alpha"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(j["pipeline"]["scan"]["merge_max_pair_mm"].get<double>(), 7.0);
  EXPECT_EQ(j["pipeline"]["cloud"]["voxel_mm"], "auto");
  EXPECT_EQ(j["pipeline"]["registration"]["method"], "location");
  EXPECT_EQ(j["calibration"]["scanner"]["hand_eye"]["azimuths"], 4);
  EXPECT_EQ(j["calibration"]["pen"]["tip_mm"], "calibrated in the run");
}

// The CLI's and the report's JSON: entries down to the line depth one per line, deeper ones
// inline; six significant digits; a figure that is not finite is null; bytes that are not
// UTF-8 do not stop the output.
TEST(JsonText, LinesDepthDigitsAndBadText) {
  nlohmann::ordered_json j{{"a", 0.052147399999999997},
                           {"b", {{"c", 1.0}, {"d", std::nan("")}}},
                           {"e", std::string("pen\xff")}};
  EXPECT_EQ(tools::json_text(j, 0),
            "{\"a\": 0.0521474, \"b\": {\"c\": 1, \"d\": null}, \"e\": \"pen\xEF\xBF\xBD\"}\n");
  EXPECT_EQ(tools::json_text(j, 1),
            "{\n  \"a\": 0.0521474,\n  \"b\": {\"c\": 1, \"d\": null},\n  \"e\": \"pen\xEF\xBF\xBD\"\n}\n");
  EXPECT_TRUE(tools::figure(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_EQ(nlohmann::json::parse(tools::json_text(j, 2))["b"]["c"], 1);
}

// A path's errors are placed where its points are along the reference, so that paths that start
// elsewhere (a trimmed end, a run that began late) line up in the report's plots.
TEST(Evaluate, ErrorsArePlacedAlongTheReference) {
  core::Points reference, path;
  for (int i = 0; i <= 100; ++i) reference.emplace_back(1e-3 * i, 0.0, 0.0);
  for (int i = 20; i <= 60; i += 10) path.emplace_back(1e-3 * i, 0.5e-3, 0.0);
  const tools::ErrorStats e = tools::error_stats(path, reference);
  ASSERT_EQ(e.arc_mm.size(), path.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    EXPECT_NEAR(e.arc_mm[i], 20.0 + 10.0 * static_cast<double>(i), 1e-9);
    EXPECT_NEAR(e.error_mm[i], 0.5, 1e-9);
  }
}

// Along a line on a face (normal +z), a path 0.3 mm above it and 0.9 mm beside it: its error is
// 0.95 mm, of which 0.3 mm lies along the face's normal (the part the scan decides); one point
// 0.5 mm into the face counts by its size.
TEST(Evaluate, TheErrorAlongTheSurfaceNormalIsItsOwnFigure) {
  core::Points reference, path;
  std::vector<Eigen::Vector3d> normals;
  for (int i = 0; i <= 100; ++i) {
    reference.emplace_back(1e-3 * i, 0.0, 0.0);
    normals.emplace_back(0.0, 0.0, 1.0);
  }
  for (int i = 10; i <= 90; i += 10) path.emplace_back(1e-3 * i, 0.9e-3, 0.3e-3);
  path.emplace_back(0.095, 0.0, -0.5e-3);
  const tools::ErrorStats e = tools::error_stats(path, reference, normals);
  ASSERT_TRUE(e.normal_present);
  EXPECT_NEAR(e.max_mm, std::hypot(0.9, 0.3), 1e-9);
  EXPECT_NEAR(e.normal_max_mm, 0.5, 1e-9);
  EXPECT_NEAR(e.normal_mean_mm, (9 * 0.3 + 0.5) / 10.0, 1e-9);
  EXPECT_FALSE(tools::error_stats(path, reference).normal_present);
}
