#include "tracetwin/sim/sim_kinect.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace tracetwin::sim {

KinectSettings load_kinect_settings(hal::ConfigSection s) {
  KinectSettings k;
  auto& in = k.intrinsics;
  in.width = static_cast<int>(s.integer("width", in.width, 16, 4096));
  in.height = static_cast<int>(s.integer("height", in.height, 16, 4096));
  in.fx = s.number("fx", in.fx, 1.0, 1e5);
  in.fy = s.number("fy", in.fx, 1.0, 1e5);
  in.cx = s.number("cx", 0.5 * in.width - 0.5, 0.0, static_cast<double>(in.width));
  in.cy = s.number("cy", 0.5 * in.height - 0.5, 0.0, static_cast<double>(in.height));
  if (in.fx != in.fy) {
    s.error("fy", "the simulated camera renders square pixels: expected fy equal to fx (" +
                      std::to_string(in.fx) + ")");
  }
  in.min_depth_m = s.number("min_depth_m", in.min_depth_m, 0.0, 100.0);
  in.max_depth_m = s.number("max_depth_m", in.max_depth_m, 0.0, 100.0);
  if (in.max_depth_m <= in.min_depth_m)
    s.error("max_depth_m", "expected max_depth_m > min_depth_m");
  k.baseline_m = 1e-3 * s.number("baseline_mm", 1e3 * k.baseline_m, 1.0, 1000.0);
  k.doff = s.number("doff", k.doff, 100.0, 5000.0);
  k.frame_rate_hz = s.number("frame_rate_hz", k.frame_rate_hz, 0.1, 1000.0);
  k.max_incidence_rad =
      M_PI / 180.0 * s.number("max_incidence_deg", 180.0 / M_PI * k.max_incidence_rad, 1.0, 90.0);
  k.correlation_window_px =
      static_cast<int>(s.integer("correlation_window_px", k.correlation_window_px, 1, 31));
  if (k.correlation_window_px % 2 == 0) s.error("correlation_window_px", "expected an odd size");
  k.correlated_fraction = s.number("correlated_fraction", k.correlated_fraction, 0.0, 1.0);
  k.erosion_px = static_cast<int>(s.integer("erosion_px", k.erosion_px, 0, 10));
  k.camera = s.text("camera", k.camera);
  auto f = s.section("features");
  k.axial_noise = f.boolean("axial_noise", true);
  k.lateral_noise = f.boolean("lateral_noise", true);
  k.quantise = f.boolean("quantise", true);
  k.shadow = f.boolean("shadow", true);
  k.grazing = f.boolean("grazing", true);
  k.range_gate = f.boolean("range_gate", true);
  k.correlated = f.boolean("correlated", true);
  k.erosion = f.boolean("erosion", true);
  f.finish();
  s.finish();
  return k;
}

double kinect_axial_sigma(double z, double theta) {
  // Nguyen, Izadi, Lovell 2012 as implemented in RotorS (REFERENCE.md §2).
  double s = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
  if (theta > M_PI / 3.0) {
    const double d = M_PI / 2.0 - theta;
    s += 0.0001 * theta * theta / (std::sqrt(z) * d * d);
  }
  return s;
}

double kinect_lateral_sigma_px(double theta) {
  return 0.8 + 0.035 * theta / (M_PI / 2.0 - theta);
}

namespace {
// xoshiro256** with Box–Muller pairs: a fast, seeded source of standard normal deviates
// (several hundred thousand per frame).
class FastNormal {
 public:
  explicit FastNormal(std::uint64_t seed) {
    for (auto& w : s_) {  // splitmix64
      seed += 0x9E3779B97F4A7C15ull;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      w = z ^ (z >> 31);
    }
  }
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = static_cast<double>(next() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * M_PI * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9, t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Unit-variance noise correlated over a k×k window: white noise box-filtered (separable
// running sums), scaled by k.
std::vector<float> correlated_field(int W, int H, int k, FastNormal& n) {
  std::vector<float> white(static_cast<std::size_t>(W) * H), tmp(white.size()), out(white.size());
  for (auto& x : white) x = static_cast<float>(n());
  const int r = k / 2;
  for (int v = 0; v < H; ++v) {  // horizontal, edges clamped
    const float* row = &white[static_cast<std::size_t>(v) * W];
    float* dst = &tmp[static_cast<std::size_t>(v) * W];
    double acc = 0.0;
    for (int i = -r; i <= r; ++i) acc += row[std::clamp(i, 0, W - 1)];
    for (int u = 0; u < W; ++u) {
      dst[u] = static_cast<float>(acc);
      acc += row[std::min(u + r + 1, W - 1)] - row[std::max(u - r, 0)];
    }
  }
  const float scale = 1.0f / static_cast<float>(k);  // sum of k² unit normals has σ = k
  for (int u = 0; u < W; ++u) {
    double acc = 0.0;
    for (int i = -r; i <= r; ++i)
      acc += tmp[static_cast<std::size_t>(std::clamp(i, 0, H - 1)) * W + u];
    for (int v = 0; v < H; ++v) {
      out[static_cast<std::size_t>(v) * W + u] = static_cast<float>(acc) * scale;
      acc += tmp[static_cast<std::size_t>(std::min(v + r + 1, H - 1)) * W + u] -
             tmp[static_cast<std::size_t>(std::max(v - r, 0)) * W + u];
    }
  }
  return out;
}
}  // namespace

SimKinect::SimKinect(std::shared_ptr<World> world, const KinectSettings& settings)
    : world_(std::move(world)), settings_(settings) {
  camera_ = world_->camera_id(settings_.camera);
  const auto& k = settings_.intrinsics;
  renderer_ = std::make_unique<DepthRenderer>(world_->model(), k.width, k.height);
  if (settings_.shadow) {
    projector_renderer_ = std::make_unique<DepthRenderer>(world_->model(), k.width, k.height);
  }
  rng_ = world_->rng("kinect");
}

SimKinect::~SimKinect() = default;

Eigen::Isometry3d SimKinect::T_world_camera() const {
  return world_->camera_pose(camera_);
}

hal::DepthFrame SimKinect::capture() {
  world_->advance(1.0 / settings_.frame_rate_hz);
  const auto& K = settings_.intrinsics;
  const int W = K.width, H = K.height;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  const Eigen::Isometry3d T_wc = T_world_camera();
  truth_ = renderer_->render_from(world_->data(), T_wc, K.fx, K.cx, K.cy);
  const std::vector<float>& z = truth_.depth_m;
  FastNormal normal(rng_());

  // Incidence angle θ from the true surface: normal by central differences of the points.
  auto point = [&](int u, int v) {
    return K.unproject(u, v, z[static_cast<std::size_t>(v) * W + u]);
  };
  std::vector<float> theta(N, static_cast<float>(M_PI / 2));
  for (int v = 1; v + 1 < H; ++v) {
    for (int u = 1; u + 1 < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (!std::isfinite(z[i]) || !std::isfinite(z[i - 1]) || !std::isfinite(z[i + 1]) ||
          !std::isfinite(z[i - W]) || !std::isfinite(z[i + W]))
        continue;
      const Eigen::Vector3d n =
          (point(u + 1, v) - point(u - 1, v)).cross(point(u, v + 1) - point(u, v - 1));
      const Eigen::Vector3d p = point(u, v);
      const double c = std::abs(n.dot(p)) / (n.norm() * p.norm());
      theta[i] = static_cast<float>(std::acos(std::min(1.0, c)));
    }
  }

  // The projector's view, for its shadow: a render from 7.5 cm to the camera's −x, wider so
  // that everything the camera sees falls inside it.
  DepthImage proj;
  const double fp = 0.8 * K.fx, cxp = 0.5 * W - 0.5, cyp = 0.5 * H - 0.5;
  if (settings_.shadow) {
    const Eigen::Isometry3d T_wp = T_wc * Eigen::Translation3d(-settings_.baseline_m, 0.0, 0.0);
    proj = projector_renderer_->render_from(world_->data(), T_wp, fp, cxp, cyp);
  }

  std::vector<float> corr;
  const double rho = settings_.correlated ? settings_.correlated_fraction : 0.0;
  if (settings_.axial_noise && rho > 0.0) {
    corr = correlated_field(W, H, settings_.correlation_window_px, normal);
  }
  const double a_white = std::sqrt(1.0 - rho), a_corr = std::sqrt(rho);
  const double bf8 = 8.0 * settings_.baseline_m * K.fx;

  hal::DepthFrame f;
  f.time_s = world_->time();
  f.intrinsics = K;
  f.depth_m.assign(N, 0.0f);
  f.valid.assign(N, 0);
  f.raw.assign(N, 2047);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      double zi = z[i];
      if (!std::isfinite(zi)) continue;
      const double th = theta[i];
      if (settings_.grazing && th > settings_.max_incidence_rad) continue;
      if (settings_.shadow) {
        // The point in the projector frame (camera at +b along its x).
        const Eigen::Vector3d P =
            K.unproject(u, v, zi) + Eigen::Vector3d(settings_.baseline_m, 0, 0);
        const double up = fp * P.x() / P.z() + cxp, vp = fp * P.y() / P.z() + cyp;
        const int iu = static_cast<int>(std::lround(up)), iv = static_cast<int>(std::lround(vp));
        if (iu < 0 || iv < 0 || iu >= W || iv >= H) continue;  // not lit
        const double zp = proj.at(iu, iv);
        if (zp < P.z() - (0.01 * P.z() + 0.002)) continue;  // something nearer blocks the light
      }
      if (settings_.lateral_noise) {
        // Lateral error: the depth is measured a little off the pixel (σL(θ) px). It only
        // changes the result near depth steps; elsewhere the surface is locally smooth.
        const int uu = std::clamp(u, 2, W - 3), vv = std::clamp(v, 2, H - 3);
        const double jump =
            std::max({std::abs(z[i] - z[static_cast<std::size_t>(vv) * W + uu - 2]),
                      std::abs(z[i] - z[static_cast<std::size_t>(vv) * W + uu + 2]),
                      std::abs(z[i] - z[static_cast<std::size_t>(vv - 2) * W + uu]),
                      std::abs(z[i] - z[static_cast<std::size_t>(vv + 2) * W + uu])});
        if (!(jump < 0.01)) {
          const double sl = kinect_lateral_sigma_px(std::min(th, 1.5));
          const int su = std::clamp(static_cast<int>(std::lround(u + sl * normal())), 0, W - 1);
          const int sv = std::clamp(static_cast<int>(std::lround(v + sl * normal())), 0, H - 1);
          zi = z[static_cast<std::size_t>(sv) * W + su];
          if (!std::isfinite(zi)) continue;
        }
      }
      if (settings_.axial_noise) {
        const double e = a_white * normal() + (corr.empty() ? 0.0 : a_corr * corr[i]);
        zi += kinect_axial_sigma(zi, th) * e;
      }
      int raw = -1;
      if (settings_.quantise) {
        const double kd = settings_.doff - bf8 / zi;
        raw = static_cast<int>(std::lround(kd));
        if (raw < 0 || raw > 2046) continue;
        zi = bf8 / (settings_.doff - raw);
      }
      if (settings_.range_gate && (zi < K.min_depth_m || zi > K.max_depth_m)) continue;
      f.depth_m[i] = static_cast<float>(zi);
      f.valid[i] = 1;
      if (raw >= 0) f.raw[i] = static_cast<std::uint16_t>(raw);
    }
  }
  if (settings_.erosion && settings_.erosion_px > 0) {
    for (int pass = 0; pass < settings_.erosion_px; ++pass) {
      const std::vector<std::uint8_t> m = f.valid;
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
          const std::size_t i = static_cast<std::size_t>(v) * W + u;
          if (!m[i]) continue;
          const bool edge = u == 0 || v == 0 || u == W - 1 || v == H - 1 || !m[i - 1] ||
                            !m[i + 1] || !m[i - W] || !m[i + W];
          if (edge) {
            f.valid[i] = 0;
            f.raw[i] = 2047;
          }
        }
    }
  }
  f.derive_from_depth_m();
  if (!settings_.quantise) f.raw.clear();
  return f;
}

}  // namespace tracetwin::sim
