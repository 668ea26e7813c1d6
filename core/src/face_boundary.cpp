#include "tracetwin/core/face_boundary.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>

#include "pcl_points.hpp"

namespace tracetwin::core {

namespace {
using Eigen::Vector3d;
using detail::to_pcl;
using detail::to_pcl_point;

// The face the path point lies on: the neighbours whose normals lie within this of the nearest
// point's. A face's MLS normals scatter by a few degrees; a crease of 20° or more is another face.
constexpr double kFaceNormalDeg = 20.0;
// ... and within this of its plane: the Kinect's depth noise at 0.5-1 m is σ 1-3 mm
// (REFERENCE.md §2) before smoothing; a step down to another face (a plate's 10 mm) is beyond.
constexpr double kFacePlaneM = 2e-3;
// The slab along the path whose points say where the face ends at this path point: a few point
// spacings, short enough that a corner's other leg 2 mm away stays out of it.
constexpr double kSlabM = 2e-3;
// The face reaches the window's rim on its own side when its points come this close to it.
constexpr double kRimM = 2.5e-3;

// Where the face beside path point i ends across the path, if it does: the outermost face
// point's offset `end` along `across` (pointing out of the face), the face's point spacing and
// its plane.
struct FaceEnd {
  Vector3d across, n, centre;
  double end = 0.0, spacing = 0.0;
};

std::optional<FaceEnd> face_end_at(const Points& path, const std::vector<double>& arc, std::size_t i,
                                   const SurfaceCloud& cloud, pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
                                   double radius_m) {
  const Vector3d& p = path[i];
  // The path's direction: the chord over ± 5 mm of arc (the hand's wobble averaged).
  const Vector3d t = chord_direction(path, arc, i, 5e-3);
  if (t.isZero()) return std::nullopt;
  std::vector<int> idx;
  std::vector<float> d2;
  if (tree.radiusSearch(to_pcl_point(p), radius_m, idx, d2) < 10) return std::nullopt;
  const auto nearest = static_cast<std::size_t>(idx.front());  // sorted by distance
  const Vector3d n0 = cloud.normals[nearest], q0 = cloud.points[nearest];
  const Vector3d along = (t - t.dot(n0) * n0).normalized();
  const Vector3d across = n0.cross(along);
  const double cos_face = std::cos(kFaceNormalDeg * M_PI / 180.0);
  double lo = 0.0, hi = 0.0;
  bool any = false;
  Vector3d centre = Vector3d::Zero();
  int n = 0;
  for (int k : idx) {
    const auto j = static_cast<std::size_t>(k);
    const Vector3d d = cloud.points[j] - p;
    if (cloud.normals[j].dot(n0) < cos_face || std::abs(n0.dot(cloud.points[j] - q0)) > kFacePlaneM)
      continue;
    centre += cloud.points[j];
    ++n;
    if (std::abs(along.dot(d)) > kSlabM) continue;
    const double u = across.dot(d);
    lo = any ? std::min(lo, u) : u;
    hi = any ? std::max(hi, u) : u;
    any = true;
  }
  if (!any || n < 10) return std::nullopt;
  const double rim = radius_m - kRimM;
  const bool open_hi = hi < rim && lo <= -rim, open_lo = lo > -rim && hi >= rim;
  if (open_hi == open_lo) return std::nullopt;  // the face on both sides, or on neither
  // The face's point spacing, one sample per s² of face: the face fills the window's disc up
  // to the chord where it ends (a circular segment's area).
  const double R = radius_m, c = std::clamp(open_hi ? -hi : lo, -R, R);
  const double area = R * R * std::acos(c / R) - c * std::sqrt(R * R - c * c);
  FaceEnd e;
  e.across = open_hi ? across : Vector3d(-across);
  e.end = open_hi ? hi : -lo;
  e.spacing = std::sqrt(area / n);
  e.n = n0;
  e.centre = centre / n;
  return e;
}
}  // namespace

FaceBoundary face_boundary_points(const Points& path, const SurfaceCloud& cloud,
                                  const Points& corners, const FaceBoundaryParams& params) {
  FaceBoundary out;
  if (!params.enabled || path.size() < 2 || cloud.points.size() < 10) return out;
  auto cloud_pcl = to_pcl(cloud.points);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud_pcl);
  pcl::KdTreeFLANN<pcl::PointXYZ> corner_tree;
  auto corner_pcl = to_pcl(corners);
  if (!corners.empty()) corner_tree.setInputCloud(corner_pcl);
  const std::vector<double> arc = arc_lengths(path);
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<double> spacing;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (!corners.empty() &&
        corner_tree.radiusSearch(to_pcl_point(path[i]), params.gap_m, idx, d2, 1) > 0)
      continue;
    const auto e = face_end_at(path, arc, i, cloud, tree, params.radius_m);
    if (!e) continue;
    Vector3d x = path[i] + (e->end + params.inset_samples * e->spacing) * e->across;
    x -= e->n.dot(x - e->centre) * e->n;  // onto the face's plane
    out.points.push_back(x);
    spacing.push_back(e->spacing);
  }
  if (!spacing.empty()) out.spacing_m = median(spacing);
  return out;
}

}  // namespace tracetwin::core
