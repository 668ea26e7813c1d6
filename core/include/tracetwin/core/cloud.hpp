// Point-cloud processing of a scan (thesis §5.5, Alg. 6.4.1): crop, outlier removal, MLS
// normals, edge points and corner points. PCL stays inside cloud.cpp; the interface is Eigen.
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
  double edge_curvature = 0.0;  ///< the curvature at and above which a point is an edge
  double outlier_ratio_limit =
      0.0;  ///< sor_local: the neighbour-distance ratio beyond which a point went
  Points edge_points() const;
};

/// The box process_cloud crops to first: the path's bounding box grown by `crop_radius_m`.
Eigen::AlignedBox3d crop_box(const Points& path, double crop_radius_m);

/// Crop to the path's neighbourhood, radius then statistical outlier removal, MLS smoothing
/// with normals, normals flipped toward `scanner_origin`, curvature by PCA, edge points.
/// Throws StageError("cloud") when no point lies near the path or nothing survives.
SurfaceCloud process_cloud(const Points& cloud, const Eigen::Vector3d& scanner_origin,
                           const Points& path, const CloudParams& params);

/// How far around a point the cloud's stages look before its corner point is fitted: the
/// outlier tests (twice the outlier radius: the local test compares a point's neighbours with
/// theirs), MLS, the curvature's neighbourhood and the corner's face planes, one after another.
double cloud_reach_m(const CloudParams& params);

/// crop_box of each of the paths.
std::vector<Eigen::AlignedBox3d> crop_boxes(const std::vector<Points>& paths, double crop_radius_m);

/// True when x lies in one of the boxes.
bool within_any(const std::vector<Eigen::AlignedBox3d>& boxes, const Eigen::Vector3d& x);

/// `before` (process_cloud's result) processed again near `regions` (stretches of the path
/// that views were added for) with every point of `merged` (all the views): the points within
/// crop_box(region, crop_radius) of a region are those process_cloud of `merged` would give
/// there (each stage's neighbourhood lies within the points processed again, cloud_reach_m
/// farther out), at `before`'s voxel and edge curvature; `before`'s other points stay as they
/// were. The cost is that of the regions' points, not of the whole path's.
SurfaceCloud update_cloud(const SurfaceCloud& before, const Points& merged,
                          const Eigen::Vector3d& scanner_origin, const Points& path,
                          const std::vector<Points>& regions, const CloudParams& params);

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
/// within: only the edge points inside one of these boxes (none: all).
Points corner_points(const SurfaceCloud& cloud, double radius_m, double exclude_m = 0.0,
                     double sagitta_m = 0.0, bool keep_unfitted = true,
                     const std::vector<Eigen::AlignedBox3d>* within = nullptr);

/// Edge directions (thesis §6.4, "direction space"): at every edge point (in the order of
/// edge_points()), d_s = n × c, c the principal curvature direction, taken as the direction
/// in the tangent plane along which the normals of the cloud points within `radius_m` vary
/// most (largest eigenvector of their projected covariance). Unit vectors; the sign is
/// arbitrary. Points with fewer than 5 neighbours get the zero vector (callers skip them).
std::vector<Eigen::Vector3d> edge_directions(const SurfaceCloud& cloud, double radius_m);

}  // namespace tracetwin::core
