#pragma once

#include <ostream>
#include <string>

#include "wiring.hpp"

namespace tracetwin::tools {

/// `tracetwin probe robot`: joints, absolute accuracy over the table, IK rate, real-time factor.
int probe_robot(const LoadedScenario& scenario, std::ostream& out);

/// `tracetwin probe camera`: the Kinect over the workpiece: captures per second (render +
/// error model), valid fraction, median depth; with `out_dir`, the last frame as PNGs.
int probe_camera(const LoadedScenario& scenario, const std::string& out_dir, std::ostream& out);

/// `tracetwin probe tracker`: per body valid fraction, noise, outliers; real-time factor.
/// `still`: the operator holds the pen still (the robot holds still anyway).
int probe_tracker(const LoadedScenario& scenario, double seconds, bool still, std::ostream& out);

/// The same probes on real devices (a config without the twin), through the hal interfaces:
/// tracker frame rate, valid fraction, static scatter and marker error per body; camera
/// captures per second, valid fraction and median depth over five frames; robot servo state,
/// joints, joint-limit margin and flange pose. Nothing moves.
int probe_tracker_device(const LoadedScenario& scenario, double seconds, std::ostream& out);
int probe_camera_device(const LoadedScenario& scenario, std::ostream& out);
int probe_robot_device(const LoadedScenario& scenario, std::ostream& out);

/// `tracetwin calibrate pen`: the operator pivots the pen; prints the tip offset and residual.
int calibrate_pen(const LoadedScenario& scenario, std::ostream& out);

/// `tracetwin calibrate robot`: plans `poses` robot poses, runs them through hal::Robot and
/// hal::Tracker, solves T_tracker_base and T_flange_markers, prints and writes the YAML.
int calibrate_robot(const LoadedScenario& scenario, int poses, const std::string& out_file,
                    std::ostream& out);

/// `tracetwin calibrate scanner`: the hand-eye calibration the run makes (stage "scanner
/// calibration", core/hand_eye.hpp), aimed at the tracked work body, after the robot–tracker
/// calibration (from its file, else measured first); `calibration.scanner` gives the starting
/// guess. Writes the YAML `calibration.scanner.file` reads, prints the fit's figures and, the
/// twin knowing it, the error against the real mount; progress goes to `progress`.
int calibrate_scanner(const LoadedScenario& scenario, const std::string& out_file,
                      std::ostream& out, std::ostream& progress);

}  // namespace tracetwin::tools
