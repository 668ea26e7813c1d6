#include <gtest/gtest.h>

#include "tracetwin/core/params.hpp"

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
