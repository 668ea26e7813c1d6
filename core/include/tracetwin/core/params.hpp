// Parameters of the core pipeline stages, one struct per stage, read from the scenario's
// `pipeline:` section. Lengths in the file are in mm (`*_mm`), angles in degrees (`*_deg`);
// the structs hold SI units.
#pragma once

#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/face_boundary.hpp"
#include "tracetwin/core/fusion.hpp"
#include "tracetwin/core/kalman.hpp"
#include "tracetwin/core/path.hpp"
#include "tracetwin/core/path_ends.hpp"
#include "tracetwin/core/program.hpp"
#include "tracetwin/core/registration.hpp"
#include "tracetwin/core/scanning.hpp"
#include "tracetwin/core/target_frames.hpp"
#include "tracetwin/hal/config.hpp"

#include <string>
#include <vector>

namespace tracetwin::core {

/// Resampling in space (thesis §6.2).
struct ResampleParams {
  double spacing_m = 1.5e-3;  ///< `resample_mm`, thesis Fig. 6.2 uses 1.5 mm
};

struct PipelineParams {
  FilterParams filter;              ///< `pipeline.filter`
  ResampleParams resample;          ///< `pipeline.resample_mm`
  SegmentParams segment;            ///< `pipeline.segment`
  ClassifyParams classify;          ///< `pipeline.classify`
  ReconstructParams reconstruct;    ///< `pipeline.reconstruct`
  ProgramParams program;            ///< `pipeline.program`
  CloudParams cloud;                ///< `pipeline.cloud`
  FaceBoundaryParams boundary;      ///< `pipeline.cloud.boundary*`: edges where a face ends
  RegistrationParams registration;  ///< `pipeline.registration`
  SurfaceReconstructParams fusion;  ///< `pipeline.fusion`: surface-assisted reconstruction
  ScanParams scan;                  ///< `pipeline.scan`: poses, acquisition, merge
  FrameParams frames;               ///< `pipeline.frames`: target frame normals
  PathEndParams ends;               ///< `pipeline.ends`: the path's ends trimmed to the edge
};

/// Reads `pipeline:`; problems (wrong type, out of range, unknown key) go to its diagnostics.
PipelineParams load_pipeline_params(hal::ConfigSection pipeline);

/// One key of `pipeline:` as a scenario file writes it: its value in the file's units (mm,
/// deg, s), its range and what it means. The reader above and this list walk the same table.
struct ParamEntry {
  /// Vector: [x, y, z] in `unit` (values); File: a path (text, empty when none); Poses: a
  /// list of poses (number: how many).
  enum class Type { Number, Integer, Boolean, Choice, Text, File, Vector, Poses };
  std::string key;  ///< "section.key", or "key" at the top of `pipeline:`
  Type type = Type::Number;
  std::string unit;  ///< "mm", "deg", "mm/s", "s", or empty for a ratio or count
  double min = 0.0, max = 0.0;
  std::vector<std::string> choices;
  std::string meaning;
  double number = 0.0;     ///< Number, Integer
  bool flag = false;       ///< Boolean
  std::string text;        ///< Choice, Text, File
  std::vector<double> values;  ///< Vector
  bool automatic = false;      ///< unset: the pipeline derives it in the run ("auto"; a Vector:
                               ///< calibrated in the run)
};

/// Every pipeline parameter with its value in `params`, in the order of the file's sections.
std::vector<ParamEntry> pipeline_param_entries(const PipelineParams& params = {});

}  // namespace tracetwin::core
