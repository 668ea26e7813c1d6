#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tracetwin/hal/tracker.hpp"
#include "tracetwin/hal/types.hpp"

namespace tracetwin::hal {

const RigidBodySample& TrackerFrame::body(const std::string& name) const {
  for (const auto& b : bodies) {
    if (b.name == name) return b;
  }
  throw std::out_of_range("tracker frame " + std::to_string(frame_number) +
                          " has no rigid body named '" + name + "'");
}

void DepthFrame::derive_from_depth_m() {
  const std::size_t n = pixel_count();
  if (depth_m.size() != n || valid.size() != n) {
    throw std::invalid_argument(
        "DepthFrame: depth_m and valid must have width*height = " + std::to_string(n) + " entries");
  }
  depth_mm.assign(n, 0);
  points.clear();
  point_pixel.clear();
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) count += valid[i] ? 1 : 0;
  points.reserve(count);  // one allocation: first-touch page faults dominate otherwise
  point_pixel.reserve(count);
  const int w = intrinsics.width, h = intrinsics.height;
  for (int v = 0; v < h; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    for (int u = 0; u < w; ++u) {
      const std::size_t i = row + static_cast<std::size_t>(u);
      if (!valid[i]) {
        depth_m[i] = 0.0f;
        continue;
      }
      const double z = depth_m[i];
      depth_mm[i] = static_cast<std::uint16_t>(std::lround(z * 1000.0));
      points.push_back(intrinsics.unproject(u, v, z));
      point_pixel.push_back(static_cast<int>(i));
    }
  }
}

RigidBodySample Tracker::measure(const std::string& body, double duration_s) {
  const auto names = body_names();
  bool known = false;
  for (const auto& n : names) known = known || n == body;
  if (!known) throw std::invalid_argument("tracker has no rigid body named '" + body + "'");
  if (!(duration_s > 0.0)) throw std::invalid_argument("measure: duration_s must be > 0");
  const int frames = std::max(1, static_cast<int>(std::lround(duration_s * rate_hz())));
  std::vector<RigidBodySample> valid;
  RigidBodySample last;
  for (int k = 0; k < frames; ++k) {
    const TrackerFrame f = next_frame();
    last = f.body(body);
    if (last.valid) valid.push_back(last);
  }
  RigidBodySample out = last;
  out.valid = !valid.empty();
  if (!out.valid) {
    out.pose = Eigen::Isometry3d::Identity();
    return out;
  }
  // A held body's samples differ by noise; a frame whose fit took a reflection for a marker, or
  // a marker half hidden (its centroid off), fits its markers worse and sits apart. Such frames
  // are left out: marker error over 3× the median, or position farther from the median
  // position than 3× the median such distance (and over 0.05 mm, the tracker's static scatter).
  auto median_of = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::vector<double> err, axis[3];
  for (const auto& s : valid) {
    err.push_back(s.mean_marker_error_m);
    for (int a = 0; a < 3; ++a) axis[a].push_back(s.pose.translation()[a]);
  }
  const double err_lim = 3.0 * median_of(err);
  const Eigen::Vector3d centre(median_of(axis[0]), median_of(axis[1]), median_of(axis[2]));
  std::vector<double> dist;
  for (const auto& s : valid) dist.push_back((s.pose.translation() - centre).norm());
  const double dist_lim = std::max(3.0 * median_of(dist), 0.05e-3);
  Eigen::Vector3d sum_t = Eigen::Vector3d::Zero();
  Eigen::Vector4d sum_q = Eigen::Vector4d::Zero();
  double sum_err = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < valid.size(); ++k) {
    const RigidBodySample& s = valid[k];
    if ((err_lim > 0.0 && s.mean_marker_error_m > err_lim) || dist[k] > dist_lim) continue;
    Eigen::Quaterniond q(s.pose.rotation());
    Eigen::Vector4d qv(q.w(), q.x(), q.y(), q.z());
    if (count > 0 && qv.dot(sum_q) < 0.0) qv = -qv;  // same hemisphere before averaging
    sum_q += qv;
    sum_t += s.pose.translation();
    sum_err += s.mean_marker_error_m;
    ++count;
  }
  if (count == 0) {  // cannot happen (the median sample passes both), but never divide by 0
    out.valid = false;
    out.pose = Eigen::Isometry3d::Identity();
    return out;
  }
  const Eigen::Vector4d qm = sum_q.normalized();
  out.pose = Eigen::Isometry3d::Identity();
  out.pose.linear() = Eigen::Quaterniond(qm[0], qm[1], qm[2], qm[3]).toRotationMatrix();
  out.pose.translation() = sum_t / count;
  out.mean_marker_error_m = sum_err / count;
  return out;
}

}  // namespace tracetwin::hal

namespace tracetwin::hal {
void Tracker::start_recording() {
  throw std::runtime_error(
      "this tracker cannot be asked to record a demonstration (no end-of-teaching signal)");
}
void Tracker::stop_recording() {
  throw std::runtime_error("this tracker cannot be asked to stop a take");
}
}  // namespace tracetwin::hal
