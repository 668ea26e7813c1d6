// The cell calibration file: every calibration a run makes (robot–tracker, tool TCP, scanner
// hand-eye, pen tip), each with its residual, in one YAML that `calibration.file` reads back
// (`tracetwin calibrate all SCENARIO --out FILE` writes it).
#pragma once

#include <string>

#include "tracetwin/core/pipeline.hpp"

namespace tracetwin::core {

/// The calibrations `r` made or used: sections robot {tracker_base, flange_markers,
/// residuals}, tool {body, body_tcp_xyz_mm, rms_mm}, scanner {body, body_scanner, rms_mm},
/// pen {body, tip_mm, rms_mm} (rms_mm only where the run measured it).
std::string cell_calibration_yaml(const PipelineResult& r, const PipelineSetup& s);

/// Reads FILE into `s`: each section present sets that calibration as given (no stage runs
/// for it). Throws hal::ConfigError naming the file, line and field.
void read_cell_calibration(const std::string& file, PipelineSetup& s);

}  // namespace tracetwin::core
