// Point-cloud processing of a scan (thesis §5.5, Alg. 6.4.1) and target frames (§6.6).
// PCL stays inside cloud.cpp; the interface is plain Eigen.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core {

/// Cloud processing parameters (`pipeline.cloud`).
struct CloudParams {
  double crop_radius_m = 25e-3;      ///< `crop_radius_mm`: keep points this close to the path
  double outlier_radius_m = 5e-3;    ///< `outlier_radius_mm`: radius outlier removal ...
  int outlier_min_neighbours = 5;    ///< `outlier_min_neighbours`: ... needs this many within it
  int sor_neighbours = 20;           ///< `sor_neighbours`: statistical outlier removal, k
  double sor_stddev = 2.0;           ///< `sor_stddev`: mean distance beyond μ + this·σ goes
  /// `sor_local`: the statistical outlier removal judges each point's mean distance to its
  /// sor_neighbours nearest against theirs (the ratio to their median; beyond the ratios'
  /// median + sor_stddev · 1.4826 · MAD it goes) instead of against the whole cloud's (false:
  /// PCL's global μ + sor_stddev · σ). A depth camera samples a face seen at incidence θ
  /// sparser by cos θ and a farther one by the square of the range, so the global test takes
  /// a slanted face for outliers and drops it whole (test_cloud: a face sampled at a quarter
  /// of the top's density, none of it kept); the local one keeps it and still drops scattered
  /// points. The robust bound: the outliers do not widen the bound that is to find them.
  bool sor_local = true;
  /// `voxel_mm`: after the crop, the points in each cube of this edge become their centroid
  /// (0: off). Views that overlap multiply the density where they do, and moving least squares
  /// costs points × neighbours. Unset (negative here), the pipeline takes the scanner's pixel
  /// footprint at the scan stand-off (stand-off / fx: about 1 mm at 0.55 m and 580 px,
  /// REFERENCE.md §2): one view's sampling is kept, overlapping views add no points.
  double voxel_m = -1.0;
  /// `max_points`: the points the cropped cloud keeps at most after the voxel filter (0: no
  /// bound). The cloud's cost is points × neighbours in every stage after it; a long or
  /// turning path seen from many views (a corner: both legs' top and side faces) has more
  /// surface within crop_radius than a straight edge's two faces. Beyond the bound the voxel
  /// grows by √(points / max_points) (a surface's count goes with 1 / voxel² once the voxel is
  /// coarser than the points' spacing), so the cloud covers the same surface, sampled coarser.
  /// 12 000 points is a 250 mm edge's two faces within the crop radius at the default voxel.
  int max_points = 12000;
  double mls_radius_m = 10e-3;       ///< `mls_radius_mm`: moving least squares radius
  int mls_order = 2;                 ///< `mls_order`: its polynomial order
  double curvature_radius_m = 5e-3;  ///< `curvature_radius_mm`: PCA neighbourhood
  double edge_fraction = 0.15;       ///< `edge_fraction`: top curvature share marked as edge
  /// `corner_radius_mm`: corner_points' face-plane neighbourhood. MLS rounds the faces within
  /// about its radius of an edge; planes fitted closer than that tilt (at 8 mm with a 10 mm MLS
  /// radius the corner sat 4.5 mm inside a face seen at 63°; at 20 mm, 0.2 mm: test_scanning).
  double corner_radius_m = 20e-3;
  /// `corner_exclude_mm`: corner_points refits the face planes without the points this close
  /// to the edge line (0: off). About 1.2 MLS radii: MLS rounds an edge over its radius, and
  /// planes fitted to the rounded points put the corner a few tenths of a millimetre inside
  /// the part (metrics.stages.scan_edges_within_5mm shows the offset across the edge).
  double corner_exclude_m = 12e-3;
  /// `corner_sagitta_mm`: a face curved along the edge (a cylinder's wall, radius R) fitted by
  /// a plane over a chord of half-width w lies about w²/(6R) inside it (0.9 mm for w = 20 mm
  /// on the Ø150 cylinder): the refit keeps the points within w = sqrt(6 R · this) along the
  /// edge, R estimated from how the face's normals turn along it (0: off; flat faces: all).
  double corner_sagitta_m = 0.1e-3;
  /// `corner_keep_unfitted`: corner_points keeps an edge point with only one face around it
  /// (a face beyond the edge not scanned) as it is; false (default) leaves it out: such points
  /// lie on the seen face inside the corner, up to the MLS radius from the true edge, and
  /// pull the registered path toward the seen face by as much.
  bool corner_keep_unfitted = false;
};

/// A processed scan in the tracker frame.
struct SurfaceCloud {
  Points points;
  std::vector<Eigen::Vector3d> normals;  ///< unit, toward the scanner
  std::vector<double> curvature;         ///< surface variation λ3 / (λ1 + λ2 + λ3)
  std::vector<std::uint8_t> edge;        ///< 1 for the top `edge_fraction` by curvature
  std::size_t input = 0, cropped = 0, after_radius = 0, after_statistical = 0;
  double voxel_m = 0.0;  ///< the voxel edge used (CloudParams::voxel_m, grown by max_points)
  Points edge_points() const;
};

/// Crop to the path's neighbourhood, radius then statistical outlier removal, MLS smoothing
/// with normals, normals flipped toward `scanner_origin`, curvature by PCA, edge points.
/// Throws StageError("cloud") when no point lies near the path or nothing survives.
SurfaceCloud process_cloud(const Points& cloud, const Eigen::Vector3d& scanner_origin,
                           const Points& path, const CloudParams& params);

/// Edge points moved onto the corner: around each edge point, the cloud's normals form two
/// tight clusters (the two faces); a plane is fitted to each face's points within `radius_m`
/// and the point is projected onto the planes' intersection line. Where no two faces are found
/// (a crease too soft, a border) the point is kept as it is. MLS rounds an edge, so the raw
/// edge band lies inside the corner; the projected points lie on it.
/// exclude_m > 0: the face points within exclude_m of the first intersection line are dropped
/// and both planes refitted (MLS rounds the faces within about its radius of the edge, which
/// tilts planes fitted across that band).
/// sagitta_m > 0 (with exclude_m > 0): a face curved along the edge is refitted only over the
/// stretch along the edge where a plane stays within about sagitta_m of it.
/// keep_unfitted false: an edge point where no two faces are found is left out instead of
/// kept as it is (it lies on the one face seen, inside the corner).
Points corner_points(const SurfaceCloud& cloud, double radius_m, double exclude_m = 0.0,
                     double sagitta_m = 0.0, bool keep_unfitted = true);

/// Edge directions (thesis §6.4, "direction space"): at every edge point (in the order of
/// edge_points()), d_s = n × c, c the principal curvature direction, taken as the direction
/// in the tangent plane along which the normals of the cloud points within `radius_m` vary
/// most (largest eigenvector of their projected covariance). Unit vectors; the sign is
/// arbitrary. Points with fewer than 5 neighbours get the zero vector (callers skip them).
std::vector<Eigen::Vector3d> edge_directions(const SurfaceCloud& cloud, double radius_m);

/// `pipeline.frames`: how target frames get their normals.
struct FrameParams {
  double normal_radius_m = 20e-3;     ///< `normal_radius_mm`: path_normals' neighbourhood
  double smoothing_m = 15e-3;         ///< `smoothing_mm`: normals averaged over ± this arc length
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
