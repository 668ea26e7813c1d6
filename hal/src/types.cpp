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
  const int w = intrinsics.width;
  for (std::size_t i = 0; i < n; ++i) {
    if (!valid[i]) {
      depth_m[i] = 0.0f;
      continue;
    }
    const double z = depth_m[i];
    depth_mm[i] = static_cast<std::uint16_t>(std::lround(z * 1000.0));
    const int u = static_cast<int>(i % static_cast<std::size_t>(w));
    const int v = static_cast<int>(i / static_cast<std::size_t>(w));
    points.push_back(intrinsics.unproject(u, v, z));
    point_pixel.push_back(static_cast<int>(i));
  }
}

RigidBodySample Tracker::measure(const std::string& body, double duration_s) {
  const auto names = body_names();
  bool known = false;
  for (const auto& n : names) known = known || n == body;
  if (!known) throw std::invalid_argument("tracker has no rigid body named '" + body + "'");
  if (!(duration_s > 0.0)) throw std::invalid_argument("measure: duration_s must be > 0");
  const int frames = std::max(1, static_cast<int>(std::lround(duration_s * rate_hz())));
  Eigen::Vector3d sum_t = Eigen::Vector3d::Zero();
  Eigen::Vector4d sum_q = Eigen::Vector4d::Zero();
  double sum_err = 0.0;
  int count = 0;
  RigidBodySample last;
  for (int k = 0; k < frames; ++k) {
    const TrackerFrame f = next_frame();
    const RigidBodySample& s = f.body(body);
    last = s;
    if (!s.valid) continue;
    Eigen::Quaterniond q(s.pose.rotation());
    Eigen::Vector4d qv(q.w(), q.x(), q.y(), q.z());
    if (count > 0 && qv.dot(sum_q) < 0.0) qv = -qv;  // same hemisphere before averaging
    sum_q += qv;
    sum_t += s.pose.translation();
    sum_err += s.mean_marker_error_m;
    ++count;
  }
  RigidBodySample out = last;
  out.valid = count > 0;
  if (!out.valid) {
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
}  // namespace tracetwin::hal
