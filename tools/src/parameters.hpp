// The pipeline's parameters as the report writes them and `tracetwin params` lists them, both
// from core::pipeline_param_entries (the list the scenario reader walks).
#pragma once

#include <string>

#include <nlohmann/json_fwd.hpp>

#include "tracetwin/core/params.hpp"
#include "tracetwin/core/pipeline.hpp"

namespace tracetwin::tools {

/// report.json's `parameters`: every pipeline.* and calibration.* key with its resolved value,
/// nested by section as in the scenario file.
nlohmann::ordered_json parameters_json(const core::PipelineParams& p, const core::PipelineSetup& s);

/// `tracetwin params`: every pipeline.* and calibration.* key with its default (or its value in
/// p and s), range, unit and meaning, as aligned text, as a JSON array, or as the Markdown page
/// docs/parameters.md.
std::string params_text(const core::PipelineParams& p = {}, const core::PipelineSetup& s = {});
std::string params_json_text(const core::PipelineParams& p = {}, const core::PipelineSetup& s = {});
std::string params_markdown(const core::PipelineParams& p = {}, const core::PipelineSetup& s = {});

/// An HTML table of every pipeline.* and calibration.* key with its value in `p` and `s`, unit
/// and meaning; the rows whose value differs from the default are marked (class "set").
std::string params_html_table(const core::PipelineParams& p, const core::PipelineSetup& s);

}  // namespace tracetwin::tools
