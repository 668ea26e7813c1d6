// What the twin knows and the real cell never could: true poses and the workpiece's exact task
// curves. Only the evaluator, tests and probes use this; core/ never sees it (DESIGN.md).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

/// A task curve on the workpiece: points with the surface normal the tool works against.
struct TaskCurve {
  std::string name;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;  ///< unit surface normal at each point
  bool closed = false;
};

class GroundTruth {
 public:
  explicit GroundTruth(std::shared_ptr<const World> world);

  /// True poses in the tracker frame.
  Eigen::Isometry3d T_tracker_world() const;
  Eigen::Isometry3d flange() const;   ///< the real flange (site tool0)
  Eigen::Isometry3d tcp() const;      ///< the real tool tip (site tcp)
  Eigen::Vector3d pen_tip() const;    ///< site pen_tip
  Eigen::Isometry3d pen() const;      ///< body pen
  Eigen::Isometry3d scanner() const;  ///< the Kinect's optical frame (x right, y down, z forward)
  Eigen::Isometry3d work() const;     ///< the work platform (site work_frame)

  /// Names of the loaded workpiece's task curves.
  std::vector<std::string> curve_names() const;
  /// The curve sampled every `spacing_m` (exactly through its corners), in the tracker frame.
  /// Throws std::invalid_argument listing the known names.
  TaskCurve curve(const std::string& name, double spacing_m = 0.5e-3) const;
  /// The same in the workpiece body's frame.
  TaskCurve curve_in_workpiece(const std::string& name, double spacing_m = 0.5e-3) const;

 private:
  std::shared_ptr<const World> world_;
};

}  // namespace tracetwin::sim
