// Target frames (thesis §5.5, §6.4–§6.6): the surface normal at each path point from the
// processed scan, smoothed along the path, and the tool's frame at each point for a contact
// or a non-contact task. PCL stays in target_frames.cpp.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core {

/// `pipeline.frames`: how target frames get their normals.
struct FrameParams {
  double normal_radius_m = 20e-3;  ///< `normal_radius_mm`: path_normals' neighbourhood
  double smoothing_m = 15e-3;      ///< `smoothing_mm`: normals averaged over ± this arc length
  /// `normal_slab_mm`: path_normals takes the face points within ± this of the path point along
  /// the path (0: the whole sphere of normal_radius). On a face curved along the path the
  /// normal turns within the sphere (by tens of degrees over a 20 mm radius on a wave of
  /// 160 mm period); a slab a few millimetres thick holds the normal of the path point itself.
  double normal_slab_m = 3e-3;
  double direction_window_m = 10e-3;  ///< `direction_window_mm`: D as the chord over ± this
  /// `symmetric_tool`: the tool is symmetric about its axis, so x is kept along the path's
  /// principal direction (made ⊥ N) rather than turning with D along curves.
  bool symmetric_tool = false;
};

/// Each normal replaced by the normalised mean of the normals within ± `half_window_m` of arc
/// length along `path`, then the mean again of those within 5° of it (0: unchanged). Noise in the
/// per-point normals otherwise turns the tool back and forth along the path.
std::vector<Eigen::Vector3d> smooth_normals(const Points& path,
                                            const std::vector<Eigen::Vector3d>& normals,
                                            double half_window_m);

/// Contact-task target frames (§6.6): z = −N (the tool presses against the surface),
/// x = D (the path direction, kept), y = z × x; N is re-orthogonalised against D when they are
/// not perpendicular. `flip_direction` uses −D (for reach). One frame per path point; `normals`
/// are the surface normals at the points (pointing out of the surface).
std::vector<Eigen::Isometry3d> contact_frames(const Points& path,
                                              const std::vector<Eigen::Vector3d>& normals,
                                              bool flip_direction = false);
/// The same with D the chord over ± `direction_window_m` of arc length (clipped at the ends;
/// 0: the neighbours), and, for a tool symmetric about its axis, `fixed_x`: x is then that
/// direction made perpendicular to N (the tool does not turn about its axis along a curve)
/// instead of D, and N is kept.
struct ContactFrameOptions {
  bool flip_direction = false;
  double direction_window_m = 0.0;
  std::optional<Eigen::Vector3d> fixed_x;
};
std::vector<Eigen::Isometry3d> contact_frames(const Points& path,
                                              const std::vector<Eigen::Vector3d>& normals,
                                              const ContactFrameOptions& options);
/// Non-contact task (§6.6): z = −N, and the rotation about N chosen toward the robot:
/// x = R0 × N with R0 = μ − p_robot (μ the path's centroid), y = z × x.
std::vector<Eigen::Isometry3d> non_contact_frames(const Points& path,
                                                  const std::vector<Eigen::Vector3d>& normals,
                                                  const Eigen::Vector3d& robot_position);

/// The normal at each path point from the processed cloud. Along an edge two faces meet: of the
/// non-edge cloud points within `radius_m` (the nearest ones when none are), the two largest
/// tight clusters of normals (flat faces) are candidates; of two comparable ones the one more
/// aligned with `reference` (e.g. toward the scanner: the face it saw best) is averaged. Throws
/// StageError("target frames") for an empty cloud. With `slab_m` > 0 only the points within
/// ± slab_m of the path point along the path's direction count (when at least 20 are there).
std::vector<Eigen::Vector3d> path_normals(const Points& path, const SurfaceCloud& cloud,
                                          double radius_m, const Eigen::Vector3d& reference,
                                          double slab_m = 0.0);

}  // namespace tracetwin::core
