// The scenario's `calibration:` section: one list of keys (visit_calibration) that the reader
// walks and `tracetwin params` and report.json list.
#include <cmath>
#include <string>

#include "param_visitors.hpp"
#include "tracetwin/core/calibration.hpp"
#include "tracetwin/core/cell_calibration.hpp"
#include "tracetwin/core/pipeline.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Vector3d;

namespace {
// The most targets a given path may be sampled into: a wrong unit or a stray waypoint must not
// exhaust memory (1e5 targets: 100 m at 1 mm).
constexpr double kMaxGivenPathTargets = 1e5;

// A pose as two keys: [x, y, z] mm and [roll, pitch, yaw] deg.
template <class V>
void visit_pose(V& v, const char* xyz_key, const char* rpy_key, Isometry3d& T,
                const char* meaning_xyz, const char* meaning_rpy) {
  Vector3d t = T.translation();
  Eigen::Matrix3d R = T.linear();
  v.position(xyz_key, t, meaning_xyz);
  v.rotation(rpy_key, R, meaning_rpy);
  T.translation() = t;
  T.linear() = R;
}

template <class V>
void visit_pen(PipelineSetup& s, V& v) {
  v.section("pen");
  v.text("body", s.pen_body, "the tracker's rigid body on the teaching pen");
  v.optional_position("tip_mm", s.pen_tip_offset,
                      "the tip in the pen body's frame, calibrated before (tracetwin calibrate "
                      "pen); absent: the run pivots the pen itself");
  v.length("max_rms_mm", s.pen_max_rms_m, 0.01, 20.0, "mm",
           "the pivot calibration stops above this residual (a pivot leaves 0.1-0.3 mm)");
  v.end();
}

template <class V>
void visit_tool(PipelineSetup& s, V& v) {
  v.section("tool");
  v.text("body", s.tool_body, "the tracker's rigid body on the robot's tool");
  s.tool_tcp_given = v.given("body_tcp_xyz_mm");
  v.integer("poses", s.tool_poses, 3, 50,
            "tool calibration: orientations of the tip pivoted in the fixed cone");
  v.length("max_rms_mm", s.tool_max_rms_m, 0.01, 20.0, "mm",
           "the tool's pivot calibration stops above this residual");
  visit_pose(v, "body_tcp_xyz_mm", "body_tcp_rpy_deg", s.T_toolbody_tcp,
             "the TCP in the tool body's frame; given, used as calibrated; absent, the "
             "drawing's, its position calibrated by the run",
             "the TCP's orientation in the tool body's frame (the drawing's, kept)");
  visit_pose(v, "flange_tcp_xyz_mm", "flange_tcp_rpy_deg", s.T_flange_tcp,
             "the program's tool: the TCP in the flange's frame (the drawing's)",
             "the program's tool orientation in the flange's frame");
  v.end();
}

template <class V>
void visit_robot(PipelineSetup& s, V& v) {
  v.section("robot");
  v.file("file", s.robot_calibration_file,
         "a robot-tracker calibration (tracetwin calibrate robot); absent: the run calibrates");
  v.integer("poses", s.calibration_poses, 3, 1000,
            "robot-tracker calibration: flange poses measured by both");
  v.length("spread_mm", s.calibration_spread_m, 1.0, 2000.0, "mm",
           "the poses' spread about the work area (each axis)");
  v.angle("tilt_deg", s.calibration_tilt_rad, 0.0, 90.0,
          "the poses' tool tilt from straight down, at most");
  v.length("max_rms_mm", s.calibration_max_rms_m, 0.01, 100.0, "mm",
           "the calibration stops above this residual RMS");
  v.end();
}

template <class V>
void visit_hand_eye(PipelineSetup& s, V& v) {
  v.section("hand_eye");
  v.angle("tilt_deg", s.hand_eye_tilt_rad, 5.0, 60.0, "the tilted views' turn from straight down");
  v.length("max_rms_mm", s.hand_eye.max_rms_m, 0.1, 50.0, "mm",
           "refused above this agreement RMS of the views");
  v.length("max_sigma_mm", s.hand_eye.max_sigma_m, 0.01, 50.0, "mm",
           "refused when the views leave a direction this uncertain (formal sigma)");
  v.angle("max_sigma_deg", s.hand_eye.max_sigma_rad, 0.001, 10.0,
          "refused when the views leave a turn this uncertain (formal sigma)");
  v.integer("azimuths", s.hand_eye.azimuths, 2, 36,
            "tilted views, evenly around the straight-down ones");
  v.boolean("depth", s.hand_eye.depth,
            "fit the camera's focal length, principal point and depth distortion with the mount");
  v.length("voxel_mm", s.hand_eye.voxel_m, 0.5, 50.0, "mm",
           "each view thinned to one point per voxel (or image cell)");
  v.boolean("angular_thinning", s.hand_eye.angular_thinning,
            "thin in cells of the image rather than cubes (for noise that stays frame to frame)");
  double focal_pct = 1e2 * s.hand_eye.max_sigma_focal;
  v.number("max_sigma_focal_pct", focal_pct, 0.001, 10.0, "%",
           "with depth: refused when the focal length is left this uncertain");
  s.hand_eye.max_sigma_focal = 1e-2 * focal_pct;
  v.end();
}

template <class V>
void visit_scanner(PipelineSetup& s, V& v) {
  v.section("scanner");
  v.file("file", s.scanner_calibration_file,
         "a scanner calibration (tracetwin calibrate scanner), used as it is; absent: the run "
         "calibrates the mount (hand-eye)");
  const bool mount_given =
      v.given("body") || v.given("body_scanner_xyz_mm") || v.given("body_scanner_rpy_deg");
  v.require(s.scanner_calibration_file.empty() || !mount_given, "file",
            "a scanner calibration file and the mount's body or body_scanner_* keys: keep one");
  v.text("body", s.scanner.body, "the tracker's rigid body on the scanner");
  visit_pose(v, "body_scanner_xyz_mm", "body_scanner_rpy_deg", s.scanner.T_body_scanner,
             "the camera's optical frame in the scanner body's frame: the drawing's, only the "
             "hand-eye calibration's starting guess",
             "its orientation, as the drawing gives it");
  visit_hand_eye(s, v);
  v.end();
}

template <class V>
void visit_given_path(PipelineSetup& s, V& v) {
  const bool given = v.given("given_path");
  v.section("given_path");
  v.length("spacing_mm", s.given_path_spacing_m, 0.1, 100.0, "mm",
           "the given path sampled into one target this often");
  v.poses("waypoints", s.given_path,
          "TCP waypoints {xyz_mm, rpy_deg} in the work body's frame, executed instead of a "
          "demonstration (thesis 8.1's test path)");
  v.require(!given || s.given_path.size() >= 2, "waypoints", "expected at least two waypoints");
  double length = 0.0;
  for (std::size_t k = 1; k < s.given_path.size(); ++k)
    length += (s.given_path[k].translation() - s.given_path[k - 1].translation()).norm();
  v.require(length / s.given_path_spacing_m <= kMaxGivenPathTargets, "waypoints",
            "the path is " + std::to_string(length) + " m long: at spacing_mm " +
                std::to_string(s.given_path_spacing_m * 1e3) + " that is more than " +
                std::to_string(static_cast<long>(kMaxGivenPathTargets)) + " targets");
  v.end();
}

template <class V>
void visit_calibration(PipelineSetup& s, V& v) {
  v.file("file", s.cell_calibration_file,
         "a cell calibration file (tracetwin calibrate all): gives every calibration the "
         "scenario does not");
  visit_pen(s, v);
  visit_tool(s, v);
  visit_robot(s, v);
  visit_scanner(s, v);
  std::string task = s.contact_task ? "contact" : "non_contact";
  v.choice("task", task, {"contact", "non_contact"},
           "contact frames (the tool touches the surface, thesis 6.6) or non-contact");
  s.contact_task = task == "contact";
  visit_given_path(s, v);
  v.length("test_offset_mm", s.test_offset_m, 0.0, 500.0, "mm",
           "the test run this far back along the tool axis (thesis 8.1)");
  v.length("correction_window_mm", s.correction_window_m, 1.0, 5000.0, "mm",
           "the local correction's +- arc-length window");
  v.angle("correction_max_turn_deg", s.correction_max_turn_rad, 0.1, 360.0,
          "a correction window spans no more than this turn of any joint");
  v.length("correction_min_window_mm", s.correction_min_window_m, 0.1, 1e3 * s.correction_window_m,
           "mm", "the narrowest correction window");
  v.boolean("surface_fusion", s.surface_fusion,
            "fuse the path with the scanned surface (false: the path-only reconstruction)");
  v.text("work_body", s.work_body,
         "the tracked work object, measured after teaching and before the test run (empty: "
         "not used)");
}

// `calibration.file`: the cell calibration file gives what the scenario does not; a
// calibration in both is refused.
void merge_calibration_file(const hal::ConfigSection& c, PipelineSetup& s) {
  if (s.cell_calibration_file.empty()) return;
  const std::string& cfile = s.cell_calibration_file;
  PipelineSetup f;  // what the file has
  read_cell_calibration(cfile, f);
  auto clash = [&](bool scenario_has, const char* what) {
    if (scenario_has)
      c.error("file",
              cfile + " has the " + what + " calibration and the scenario gives it too: keep one");
  };
  if (f.pen_tip_offset) {
    clash(s.pen_tip_offset.has_value(), "pen");
    s.pen_tip_offset = f.pen_tip_offset;
    s.pen_body = f.pen_body;
  }
  if (f.tool_tcp_given) {
    clash(s.tool_tcp_given, "tool");
    s.T_toolbody_tcp.translation() = f.T_toolbody_tcp.translation();
    s.tool_tcp_given = true;
    s.tool_body = f.tool_body;
  }
  if (f.robot_calibration) {
    clash(s.robot_calibration.has_value(), "robot");
    s.robot_calibration = f.robot_calibration;
  }
  if (f.scanner_from_file) {
    clash(s.scanner_from_file, "scanner");
    s.scanner = f.scanner;
    s.scanner_from_file = true;
  }
}
}  // namespace

PipelineSetup load_pipeline_setup(hal::ConfigSection c, std::uint64_t seed) {
  PipelineSetup s;
  s.seed = seed;
  detail::load(s, c, [](auto& values, auto& v) { visit_calibration(values, v); });
  if (!s.robot_calibration_file.empty())
    s.robot_calibration = read_robot_calibration(s.robot_calibration_file);
  if (!s.scanner_calibration_file.empty()) {
    s.scanner = read_scanner_calibration(s.scanner_calibration_file);
    s.scanner_from_file = true;
  }
  merge_calibration_file(c, s);
  return s;
}

std::vector<ParamEntry> calibration_param_entries(const PipelineSetup& setup) {
  return detail::listed(setup, [](auto& values, auto& v) { visit_calibration(values, v); });
}

}  // namespace tracetwin::core
