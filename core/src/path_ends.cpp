#include "tracetwin/core/path_ends.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace tracetwin::core {

namespace {
using Eigen::Vector3d;

// Where the part's end face crosses the edge line (mean + t · axis), t, when the scanned
// surface shows one: surface points near the line's reach whose normals lie along the edge.
std::optional<double> end_face_along(const Pca& line, const Vector3d& axis, double reach,
                                     const EndFaces& faces, const PathEndParams& p) {
  if (!faces.points || !faces.normals || faces.points->size() != faces.normals->size())
    return std::nullopt;
  const double cos_max = std::cos(p.end_face_max_angle_rad);
  Vector3d centre = Vector3d::Zero(), normal = Vector3d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < faces.points->size(); ++i) {
    const Vector3d d = (*faces.points)[i] - line.mean;
    const double along = axis.dot(d);
    if (along < reach - p.end_face_radius_m || along > reach + p.end_face_radius_m) continue;
    if ((d - along * axis).norm() > p.end_face_radius_m) continue;
    Vector3d nn = (*faces.normals)[i];
    if (std::abs(nn.dot(axis)) < cos_max) continue;
    if (nn.dot(axis) < 0.0) nn = -nn;
    centre += (*faces.points)[i];
    normal += nn;
    ++n;
  }
  if (n < p.min_points) return std::nullopt;
  centre /= n;
  normal.normalize();
  return normal.dot(centre - line.mean) / normal.dot(axis);
}

// How many points at the end of `ordered` (walking from its back) lie past the edge.
std::size_t past_the_edge(const Points& ordered, const Points& edges, const PathEndParams& p,
                          const EndFaces& faces) {
  const std::size_t n = ordered.size();
  // The path's last stretch and its direction toward the end.
  std::size_t k = n - 1;
  while (k > 0 && (ordered[n - 1] - ordered[k - 1]).norm() <= p.stretch_m) --k;
  if (k == n - 1) return 0;
  const Vector3d dir = (ordered[n - 1] - ordered[k]).normalized();
  Points near;
  for (const Vector3d& e : edges) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = k; i < n; ++i) best = std::min(best, (e - ordered[i]).squaredNorm());
    if (best <= p.band_m * p.band_m) near.push_back(e);
  }
  if (static_cast<int>(near.size()) < p.min_points) return 0;
  const Pca line = pca(near);
  Vector3d axis = line.axes.col(0);
  if (axis.dot(dir) < 0.0) axis = -axis;
  double reach = -std::numeric_limits<double>::infinity();
  for (const Vector3d& e : near) reach = std::max(reach, axis.dot(e - line.mean));
  // The end face, where the surface shows it, is where the edge ends: beyond it there is no
  // part to trace (the corner points stop short of it by up to the allowance).
  const std::optional<double> face =
      p.end_face ? end_face_along(line, axis, reach, faces, p) : std::nullopt;
  std::size_t drop = 0;
  for (std::size_t i = n; i-- > 1;) {
    const Vector3d d = ordered[i] - line.mean;
    const double along = axis.dot(d);
    const double off = (d - along * axis).norm();
    const bool past = along > reach + p.allowance_m || (along > reach && off > p.off_edge_m) ||
                      (face && along > *face);
    if (!past) break;
    ++drop;
  }
  return std::min(drop, n - 2);
}
}  // namespace

PathEnds trim_path_ends(const Points& path, const Points& edges, const PathEndParams& p,
                        const EndFaces& faces) {
  PathEnds out;
  out.path = path;
  if (!p.trim || path.size() < 3 || edges.empty()) return out;
  out.trimmed_end = past_the_edge(path, edges, p, faces);
  Points reversed(path.rbegin() + static_cast<std::ptrdiff_t>(out.trimmed_end), path.rend());
  out.first = past_the_edge(reversed, edges, p, faces);
  if (path.size() - out.trimmed_end - out.first < 2) out.first = 0;
  out.path.assign(path.begin() + static_cast<std::ptrdiff_t>(out.first),
                  path.end() - static_cast<std::ptrdiff_t>(out.trimmed_end));
  return out;
}

namespace {
// How many points to drop from the front of `path` (and where its new first point goes) so that
// it starts at `at`'s projection onto it; a path that starts beyond `at` gets its first point
// moved back along its first step instead (nothing dropped).
std::pair<std::size_t, Vector3d> start_at(const Points& path, const Vector3d& at, double reach_m) {
  const Vector3d out = (path[0] - path[1]).normalized();  // outward along the first step
  const double before = (at - path[0]).dot(out);
  if (before > 0.0) return {0, path[0] + before * out};  // the path starts short of the hand
  double best = std::numeric_limits<double>::infinity(), arc = 0.0;
  std::pair<std::size_t, Vector3d> cut{0, path[0]};
  for (std::size_t i = 0; i + 1 < path.size() && arc <= reach_m; ++i) {
    const Vector3d a = path[i], ab = path[i + 1] - a;
    const double L2 = ab.squaredNorm();
    const double t = L2 > 0.0 ? std::clamp((at - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
    const Vector3d q = a + t * ab;
    if (const double d = (q - at).norm(); d < best) {
      best = d;
      cut = t >= 1.0 ? std::pair{i + 1, path[i + 1]} : std::pair{i, q};
    }
    arc += std::sqrt(L2);
  }
  return cut;
}
}  // namespace

PathEnds keep_hand_ends(const Points& registered, const Points& hand, double reach_m) {
  PathEnds e;
  e.path = registered;
  if (registered.size() < 3 || hand.size() < 2) return e;
  const auto [first, p0] = start_at(registered, hand.front(), reach_m);
  Points back(registered.rbegin(), registered.rend());
  const auto [last, p1] = start_at(back, hand.back(), reach_m);
  if (first + last + 2 > registered.size()) return e;  // the hand's ends cross: keep it all
  e.first = first;
  e.trimmed_end = last;
  e.path.assign(registered.begin() + static_cast<std::ptrdiff_t>(first),
                registered.end() - static_cast<std::ptrdiff_t>(last));
  e.path.front() = p0;
  e.path.back() = p1;
  return e;
}

std::vector<Segment> segments_within(const std::vector<Segment>& segments, const PathEnds& ends) {
  std::vector<Segment> out;
  if (ends.path.empty()) return out;
  for (Segment s : segments) {
    if (s.last < ends.first) continue;
    s.first = s.first > ends.first ? s.first - ends.first : 0;
    s.last = std::min(s.last - ends.first, ends.path.size() - 1);
    if (s.first < s.last) out.push_back(s);
  }
  return out;
}

}  // namespace tracetwin::core
