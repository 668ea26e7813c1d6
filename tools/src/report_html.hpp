// report.html: the run's verdict, every figure beside its bound, the paths in 3D with the
// workpiece, the scanner's views and the robot base, the errors along the true curve, the
// stages' times, the calibrations, the parameters, the program and the output files.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "evaluate.hpp"
#include "tracetwin/core/pipeline.hpp"
#include "training_score.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

/// A surface to draw in the 3D view: triangles in the tracker frame, metres.
struct ReportMesh {
  std::string name, colour;
  core::Points vertices;
  std::vector<int> faces;  ///< three vertex indices per triangle
};

/// What the page shows beyond the pipeline's result and its evaluation.
struct ReportContext {
  std::vector<ReportMesh> meshes;    ///< the workpiece and its platform (the twin's geometry)
  std::vector<std::string> outputs;  ///< the files written beside the report, by name
  std::string program;               ///< the final (else the test) program as JBI text
  std::string command;               ///< the run as a command
  std::string date;                  ///< when the report was written (UTC)
  std::vector<std::string> depth_previews;  ///< the scans' depth previews (PNG files)
};

/// The page, self-contained (plotly inlined, images as data URIs).
std::string report_html(const LoadedScenario& ls, const core::PipelineResult& r,
                        const Evaluation& ev, const sim::TaskCurve& truth, const TruthRecorder& rec,
                        const ReportContext& context, const std::optional<TrainingScore>& training);

}  // namespace tracetwin::tools
