// The simulated devices' registration and the sim-only scenario sections.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "tracetwin/hal/registry.hpp"
#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

/// The `cell:` section.
/// `cell.errors`: where the twin's truth departs from the drawings the pipeline starts from
/// (set exactly, or drawn with a sigma from the scenario seed). The pipeline never reads
/// these: it calibrates.
struct CellErrors {
  /// `pen_tip: {xyz_mm}`: the real tip against the pen drawing (models/pen.xml), pen frame.
  Eigen::Vector3d pen_tip_m = Eigen::Vector3d::Zero();
  /// `pen_tip_sigma: {mm}`: per axis, drawn on top. A scenario's default is 0.5 mm (a tip is
  /// 0.3-1 mm off its drawing from mounting and wear: REFERENCE.md section 8, typical); a
  /// CellConfig built in code is exact unless it says otherwise.
  double pen_tip_sigma_m = 0.0;
  /// `tool_tcp: {xyz_mm}`: the tool's real tip (site `tcp`) against its drawing
  /// (models/ia20/ia20.xml), in the tool's frame.
  Eigen::Vector3d tool_tcp_m = Eigen::Vector3d::Zero();
  /// `tool_tcp_sigma: {mm}`: per axis, drawn on top; a scenario's default is 0.5 mm, as for the
  /// pen (a tool tip is 0.3-1 mm off its drawing: REFERENCE.md section 8, typical).
  double tool_tcp_sigma_m = 0.0;
  /// `scanner_mount: {xyz_mm, rpy_deg}`: the Kinect's real optical frame against its mount
  /// drawing (models/ia20/ia20.xml), in the drawing's optical frame: T_true = T_drawing · E
  /// (rpy fixed-axis, degrees). The whole device moves: camera and projector together.
  Eigen::Isometry3d scanner_mount = Eigen::Isometry3d::Identity();
  /// `scanner_mount_sigma: {mm, deg}`: per axis, drawn on top. A scenario's default is 0.8 mm
  /// and 0.4° per axis (1.3 mm, 0.64° expected in all): a depth camera mounted by drawing is
  /// ~1-2 mm and ~0.5-1° off before hand-eye calibration (REFERENCE.md section 8).
  double scanner_mount_sigma_m = 0.0;
  double scanner_mount_sigma_rad = 0.0;
  /// `kinect: {focal_pct, principal_px: [du, dv], distortion_mm}`: the depth camera's true
  /// focal length against the nominal one the device reports (%), its principal point (px),
  /// and the size of its static depth distortion at 0.6 m in an image corner (mm).
  double kinect_focal_pct = 0.0;
  Eigen::Vector2d kinect_principal_px = Eigen::Vector2d::Zero();
  double kinect_distortion_mm = 0.0;
  /// `kinect_sigma: {focal_pct, principal_px}`: drawn on top. Kinect v1 focal lengths spread
  /// 575-594 px around the 580 px data-sheet value (~±2 %), principal points by several pixels;
  /// its static distortion makes a plane several mm non-planar at 0.6-1.3 m (REFERENCE.md
  /// section 8): 1 %, 3 px and 1 mm are realistic; the defaults are 0 (sim/src/devices.cpp).
  double kinect_focal_sigma_pct = 0.0;
  double kinect_principal_sigma_px = 0.0;
  /// `tracker_calibration_mm`: the RMS 3D error the tracker's wand calibration leaves over the
  /// tracked volume; the simulated tracker triangulates with camera poses scaled about the
  /// volume's centre (the part a wand calibration cannot pin down; sign seeded) so that its
  /// noise-free points are off by this RMS: a smooth, volume-dependent bias, as a real
  /// calibration leaves (REFERENCE.md section 8: sub-millimetre for a small volume). A
  /// scenario's default is 0.3 mm; a CellConfig built in code is exact.
  double tracker_calibration_m = 0.0;
};

struct CellConfig {
  std::string model;      ///< `model`: the cell MJCF, relative to the scenario file
  std::string workpiece;  ///< `workpiece`: the workpiece MJCF
  std::string task;       ///< `task`: the task curve on the workpiece (sim::GroundTruth)
  bool work_pose_set = false;
  Eigen::Isometry3d T_world_work = Eigen::Isometry3d::Identity();  ///< `work_pose`
  /// `work_pose_after_programming`: where the operator moves the work object once the
  /// program is made (before the test run); the pipeline follows it through the work body.
  std::optional<Eigen::Isometry3d> T_world_work_moved;
  CellErrors errors;  ///< `errors`
};
/// Reads and validates `cell:` (files must exist); problems go to its diagnostics.
CellConfig load_cell(hal::ConfigSection cell);

/// Builds the world a scenario describes and checks its task curve exists; throws
/// std::runtime_error / std::invalid_argument naming the file or the curve.
std::shared_ptr<World> make_world(const CellConfig& cell, std::uint64_t seed);

/// Registers the "sim" tracker, camera and robot drivers. The devices of one run share one
/// World, kept in the run's hal::SharedResources under "sim.world".
void register_devices(hal::DeviceRegistry& registry);
/// The one world a run's simulated devices share (`sim.world` in its shared resources), made
/// from the scenario's cell on first use.
std::shared_ptr<World> shared_world(const hal::DeviceContext& context);

}  // namespace tracetwin::sim
