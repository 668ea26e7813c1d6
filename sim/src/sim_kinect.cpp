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
  hal::read_intrinsics(s, in);
  if (in.fx != in.fy) {
    s.error("fy", "the simulated camera renders square pixels: expected fy equal to fx (" +
                      std::to_string(in.fx) + ")");
  }
  k.baseline_m = 1e-3 * s.number("baseline_mm", 1e3 * k.baseline_m, 1.0, 1000.0);
  k.doff = s.number("doff", k.doff, 100.0, 5000.0);
  k.frame_rate_hz = s.number("frame_rate_hz", k.frame_rate_hz, 0.1, 1000.0);
  k.max_incidence_rad =
      M_PI / 180.0 * s.number("max_incidence_deg", 180.0 / M_PI * k.max_incidence_rad, 1.0, 90.0);
  k.correlation_window_px =
      static_cast<int>(s.integer("correlation_window_px", k.correlation_window_px, 1, 31));
  if (k.correlation_window_px % 2 == 0) s.error("correlation_window_px", "expected an odd size");
  k.correlation_rows_px =
      static_cast<int>(s.integer("correlation_rows_px", k.correlation_rows_px, 1, 31));
  if (k.correlation_rows_px % 2 == 0) s.error("correlation_rows_px", "expected an odd size");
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
  k.static_pattern = f.boolean("static_pattern", k.static_pattern);
  k.distortion = f.boolean("distortion", k.distortion);
  k.step_margin = f.boolean("step_margin", k.step_margin);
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

double kinect_distortion_m(const DepthCameraTruth& truth, const hal::CameraIntrinsics& K, double u,
                           double v, double z) {
  const double corner2 = 0.25 * (K.width * K.width + K.height * K.height);
  const double du = u - K.cx, dv = v - K.cy;
  return truth.distortion_m * (du * du + dv * dv) / corner2 * (z * z) / 0.36;
}

double kinect_lateral_sigma_px(double theta) {
  return 0.8 + 0.035 * theta / (M_PI / 2.0 - theta);
}

namespace {
// Standard normal deviates, fast enough for several hundred thousand a frame: a seeded
// xoshiro256** picks one of 2^16 equiprobable quantiles of N(0, 1) (inverse-CDF sampling
// with a 16-bit uniform; tails reach ±4.3σ).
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
  float operator()() {
    if (bits_ == 0) {
      word_ = next();
      bits_ = 4;
    }
    --bits_;
    const auto i = static_cast<std::size_t>(word_ & 0xFFFF);
    word_ >>= 16;
    return table()[i];
  }

 private:
  static const std::vector<float>& table() {
    static const std::vector<float> t = [] {
      std::vector<float> q(65536);
      for (std::size_t i = 0; i < q.size(); ++i) {
        const double p = (static_cast<double>(i) + 0.5) / 65536.0;
        double lo = -10.0, hi = 10.0;  // bisection on Φ(x) = p
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
        }
        q[i] = static_cast<float>(0.5 * (lo + hi));
      }
      return q;
    }();
    return t;
  }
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
  std::uint64_t word_ = 0;
  int bits_ = 0;
};

// Unit-variance noise correlated over a ku × kv window: white noise box-filtered (separable
// running sums), scaled by √(ku·kv).
void correlated_field(int W, int H, int ku, int kv, FastNormal& n, std::vector<float>& white,
                      std::vector<float>& tmp, std::vector<float>& out) {
  white.resize(static_cast<std::size_t>(W) * H);
  tmp.resize(white.size());
  out.resize(white.size());
  for (auto& x : white) x = static_cast<float>(n());
  const int rh = ku / 2;
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {  // horizontal, edges clamped
    const float* row = &white[static_cast<std::size_t>(v) * W];
    float* dst = &tmp[static_cast<std::size_t>(v) * W];
    double acc = 0.0;
    for (int i = -rh; i <= rh; ++i) acc += row[std::clamp(i, 0, W - 1)];
    for (int u = 0; u < W; ++u) {
      dst[u] = static_cast<float>(acc);
      acc += row[std::min(u + rh + 1, W - 1)] - row[std::max(u - rh, 0)];
    }
  }
  // the sum of ku·kv unit normals has σ = √(ku·kv)
  const float scale = 1.0f / std::sqrt(static_cast<float>(ku * kv));
  const int rv = kv / 2;
  // vertical: a running sum per column, all columns of a row at a time (rows stay in cache)
#pragma omp parallel
  {
    std::vector<double> acc;
#pragma omp for schedule(static)
    for (int block = 0; block < (W + 63) / 64; ++block) {
      const int u0 = 64 * block, u1 = std::min(W, u0 + 64);
      acc.assign(static_cast<std::size_t>(u1 - u0), 0.0);
      for (int i = -rv; i <= rv; ++i) {
        const float* src = &tmp[static_cast<std::size_t>(std::clamp(i, 0, H - 1)) * W];
        for (int u = u0; u < u1; ++u) acc[static_cast<std::size_t>(u - u0)] += src[u];
      }
      for (int v = 0; v < H; ++v) {
        float* dst = &out[static_cast<std::size_t>(v) * W];
        const float* add = &tmp[static_cast<std::size_t>(std::min(v + rv + 1, H - 1)) * W];
        const float* sub = &tmp[static_cast<std::size_t>(std::max(v - rv, 0)) * W];
        for (int u = u0; u < u1; ++u) {
          double& a = acc[static_cast<std::size_t>(u - u0)];
          dst[u] = static_cast<float>(a) * scale;
          a += add[u] - sub[u];
        }
      }
    }
  }
}


constexpr float kNoSurface = -1.0f;  // cos θ where the surface normal is unknown (θ = 90°)

// cos θ, θ the angle between the line of sight and the true surface's normal, the normal by
// central differences of the back-projected points (rows in parallel).
void incidence_cosines(const std::vector<float>& z, const hal::CameraIntrinsics& K,
                       std::vector<float>& cos_out) {
  const int W = K.width, H = K.height;
  cos_out.assign(z.size(), kNoSurface);
  const float ifx = static_cast<float>(1.0 / K.fx), ify = static_cast<float>(1.0 / K.fy);
  const float fcx = static_cast<float>(K.cx), fcy = static_cast<float>(K.cy);
#pragma omp parallel for schedule(static)
  for (int v = 1; v < H - 1; ++v) {
    const float yv = (static_cast<float>(v) - fcy) * ify;
    const float yu = (static_cast<float>(v - 1) - fcy) * ify,
                yd = (static_cast<float>(v + 1) - fcy) * ify;
    for (int u = 1; u + 1 < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const float zc = z[i], zl = z[i - 1], zr = z[i + 1], zu = z[i - W], zd = z[i + W];
      if (!std::isfinite(zc) || !std::isfinite(zl) || !std::isfinite(zr) || !std::isfinite(zu) ||
          !std::isfinite(zd))
        continue;
      const float xc = (static_cast<float>(u) - fcx) * ifx;
      const float xl = xc - ifx, xr = xc + ifx;
      // a = P(u+1) − P(u−1), b = P(v+1) − P(v−1), n = a × b.
      const float ax = xr * zr - xl * zl, ay = yv * (zr - zl), az = zr - zl;
      const float bx = xc * (zd - zu), by = yd * zd - yu * zu, bz = zd - zu;
      const float nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
      const float px = xc * zc, py = yv * zc, pz = zc;
      cos_out[i] = std::abs(nx * px + ny * py + nz * pz) /
                   std::sqrt((nx * nx + ny * ny + nz * nz) * (px * px + py * py + pz * pz));
    }
  }
}

// The projector's shadow. The projector sits b to the camera's side s·x (s = ±1) with the
// same orientation, so the pair is rectified: a point at pixel (u, v, z) is lit along
// projector column u_p = u − s·f·b/z of the same row. Walking a row away from the projector
// (s = +1: right to left), a point is lit only if no pixel passed before reaches that
// projector column first (the ordering constraint of rectified stereo): a nearer surface on
// the projector's side casts the shadow. Exact for whatever the camera sees. `fb` = f·b (px·m).
void projector_shadow(const std::vector<float>& z, int W, int H, int side, double fb,
                      std::vector<std::uint8_t>& lit) {
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    double reach = std::numeric_limits<double>::infinity();
    for (int step = 0; step < W; ++step) {
      const int u = side > 0 ? W - 1 - step : step;
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (!std::isfinite(z[i])) continue;
      const double up = side * (u - side * fb / z[i]);  // decreasing along the walk, s = +1
      if (up > reach + 1e-3) {
        lit[i] = 0;
      } else {
        reach = up;
      }
    }
  }
}

// Block matching fails where the window straddles a depth step: a pixel on the farther side,
// within `r` pixels (half a window) of a nearer surface along its row, gets no depth.
void step_margin(const std::vector<float>& z, int W, int H, int r, std::vector<std::uint8_t>& lit) {
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * W;
    for (int u = 1; u < W; ++u) {
      const float a = z[row + u - 1], b = z[row + u];
      if (!std::isfinite(a) || !std::isfinite(b)) continue;
      const float step = b - a;
      // a step of more than 2 % of the depth: a jump between surfaces, not a slope
      if (std::abs(step) < 0.02f * std::min(a, b)) continue;
      if (step > 0) {  // b (right) is farther
        for (int k = 0; k < r && u + k < W; ++k) lit[row + u + k] = 0;
      } else {
        for (int k = 1; k <= r && u - k >= 0; ++k) lit[row + u - k] = 0;
      }
    }
  }
}

// One pixel of invalid margin around every dropout and the image border (rows in parallel;
// `copy` is a work buffer).
void erode_valid(int W, int H, hal::DepthFrame& f, std::vector<std::uint8_t>& copy) {
  copy = f.valid;
  const std::vector<std::uint8_t>& m = copy;
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (!m[i]) continue;
      const bool edge = u == 0 || v == 0 || u == W - 1 || v == H - 1 || !m[i - 1] || !m[i + 1] ||
                        !m[i - W] || !m[i + W];
      if (edge) {
        f.valid[i] = 0;
        f.raw[i] = 2047;
      }
    }
}
}  // namespace

SimKinect::SimKinect(std::shared_ptr<World> world, const KinectSettings& settings)
    : world_(std::move(world)), settings_(settings) {
  camera_ = world_->camera_id(settings_.camera);
  const auto& k = settings_.intrinsics;
  renderer_ = std::make_unique<DepthRenderer>(world_->model(), k.width, k.height);
  rng_ = world_->rng("kinect");
  // The projector beside the IR camera, rectified with it: along the camera's ±x.
  const int projector = world_->site_id("kinect_projector");
  const Eigen::Vector3d p =
      world_->camera_offset(camera_).inverse() * world_->site_offset(projector);
  if (std::abs(p.y()) > 1e-3 || std::abs(p.z()) > 1e-3 || std::abs(p.x()) < 1e-3) {
    throw std::invalid_argument(
        "site kinect_projector must lie on the depth camera's x axis (a rectified pair); it is "
        "at (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
        std::to_string(p.z()) + ") m in the camera frame");
  }
  projector_side_ = p.x() > 0.0 ? 1 : -1;
}

hal::CameraIntrinsics SimKinect::true_intrinsics() const {
  return kinect_true_intrinsics(settings_.intrinsics, world_->depth_camera_truth());
}

hal::CameraIntrinsics kinect_true_intrinsics(const hal::CameraIntrinsics& K,
                                             const DepthCameraTruth& t) {
  hal::CameraIntrinsics k = K;
  k.fx *= 1.0 + t.focal_scale;
  k.fy *= 1.0 + t.focal_scale;
  k.cx += t.principal_px.x();
  k.cy += t.principal_px.y();
  return k;
}

SimKinect::~SimKinect() = default;

Eigen::Isometry3d SimKinect::T_world_camera() const {
  return world_->camera_pose(camera_);
}

namespace {
constexpr double kStill = 1e-9;  // m, and rad-sized for rotation-matrix entries
}  // namespace

bool SimKinect::scene_unchanged(const Eigen::Isometry3d& T_wc) const {
  if (rendered_scene_.empty()) return false;
  const mjModel* m = world_->model();
  const mjData* d = world_->data();
  const std::size_t n = static_cast<std::size_t>(m->ngeom);
  if (rendered_scene_.size() != 12 * n + 12) return false;
  const double* r = rendered_scene_.data();
  for (std::size_t i = 0; i < 3 * n; ++i)
    if (std::abs(d->geom_xpos[i] - r[i]) > kStill) return false;
  for (std::size_t i = 0; i < 9 * n; ++i)
    if (std::abs(d->geom_xmat[i] - r[3 * n + i]) > kStill) return false;
  const double* c = r + 12 * n;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(T_wc.translation()[k] - c[k]) > kStill) return false;
    for (int j = 0; j < 3; ++j)
      if (std::abs(T_wc.linear()(k, j) - c[3 + 3 * k + j]) > kStill) return false;
  }
  return true;
}

void SimKinect::remember_scene(const Eigen::Isometry3d& T_wc) {
  const mjModel* m = world_->model();
  const mjData* d = world_->data();
  const std::size_t n = static_cast<std::size_t>(m->ngeom);
  rendered_scene_.assign(d->geom_xpos, d->geom_xpos + 3 * n);
  rendered_scene_.insert(rendered_scene_.end(), d->geom_xmat, d->geom_xmat + 9 * n);
  for (int k = 0; k < 3; ++k) rendered_scene_.push_back(T_wc.translation()[k]);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) rendered_scene_.push_back(T_wc.linear()(k, j));
}

hal::DepthFrame SimKinect::capture() {
  hal::DepthFrame f;
  model_frame(advance_frame({}), true, work_[0], f);
  return f;
}

hal::DepthFrame SimKinect::capture_depth() {
  hal::DepthFrame f;
  model_frame(advance_frame({}), false, work_[0], f);
  return f;
}

void SimKinect::capture_depths(int n, const std::function<void(const hal::DepthFrame&)>& take) {
  // The frames' serial part (the clock, the render, the seeds) in order; their error model two at
  // a time, one a core, each from its own seed over the same render: the frames capture_depth()
  // would give, handed over in order. Before anything they share changes (a new render, a static
  // pattern drawn again) the frames waiting on it are done.
  std::vector<Pending> pending;
  auto flush = [&] {
    const int m = static_cast<int>(pending.size());
#pragma omp parallel for schedule(static, 1) num_threads(2) if (m > 1)
    for (int k = 0; k < m; ++k)
      model_frame(pending[static_cast<std::size_t>(k)], false, work_[k], work_[k].frame);
    for (int k = 0; k < m; ++k) take(work_[k].frame);
    pending.clear();
  };
  for (int k = 0; k < n; ++k) {
    pending.push_back(advance_frame(flush));
    if (pending.size() == 2) flush();
  }
  flush();
  // The second core's buffers and the handed-over frames are not kept between views.
  work_[1] = FrameWork{};
  work_[0].frame = hal::DepthFrame{};
}

bool SimKinect::correlated_noise() const {
  return settings_.axial_noise && settings_.correlated && settings_.correlated_fraction > 0.0;
}

SimKinect::Pending SimKinect::advance_frame(const std::function<void()>& before_change) {
  // Frames on a fixed schedule, taken at the nearest physics step (see SimTracker).
  const double period = 1.0 / settings_.frame_rate_hz;
  if (next_frame_time_ <= 0.0 || next_frame_time_ < world_->time() - period) {
    next_frame_time_ = world_->time();
  }
  next_frame_time_ += period;
  world_->advance_to(next_frame_time_);
  const hal::CameraIntrinsics K = true_intrinsics();
  const int W = K.width, H = K.height;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  const Eigen::Isometry3d T_wc = T_world_camera();
  capture_poses_.push_back(T_wc);
  // A still camera over a still scene renders the same depth: the render is reused while the
  // camera and every geom stay within kStill of where they were rendered (a nanometre, far below
  // what the float depth buffer resolves at a metre), as they do between the frames of a held
  // view. What follows from the true depth alone (the incidence on the true surface, which
  // pixels the projector lights) is kept with the render it came from.
  if (!scene_unchanged(T_wc)) {
    if (before_change) before_change();
    truth_ = renderer_->render_from(world_->data(), T_wc, K.fx, K.cx, K.cy);
    remember_scene(T_wc);
    const std::vector<float>& z = truth_.depth_m;
    incidence_cosines(z, K, cos_incidence_);
    lit_.assign(N, 1);
    if (settings_.shadow)
      projector_shadow(z, W, H, projector_side_, K.fx * settings_.baseline_m, lit_);
    if (settings_.step_margin) step_margin(z, W, H, settings_.correlation_window_px / 2, lit_);
  }
  const Pending p{rng_(), world_->time()};
  if (correlated_noise() && settings_.static_pattern &&
      (!corr_valid_ || (T_wc.translation() - corr_pose_.translation()).norm() > 0.1e-3 ||
       Eigen::AngleAxisd(T_wc.linear().transpose() * corr_pose_.linear()).angle() > 0.2e-3)) {
    // A static pattern is drawn again only when the camera has moved (by more than a tenth of
    // a pixel's footprint at the stand-off, or a turn of that size), from a stream of its
    // own, so that the frames between draws do not shift it.
    if (before_change) before_change();
    FastNormal field(rng_());
    correlated_field(W, H, settings_.correlation_window_px, settings_.correlation_rows_px, field,
                     work_[0].white, work_[0].tmp, static_corr_);
    corr_pose_ = T_wc;
    corr_valid_ = true;
  }
  return p;
}

void SimKinect::model_frame(const Pending& frame, bool points, FrameWork& w,
                            hal::DepthFrame& f) const {
  const hal::CameraIntrinsics K = true_intrinsics();
  random_part(frame.seed, K, w);
  f.time_s = frame.time_s;
  device_part(K, w, f);
  f.points.clear();
  f.point_pixel.clear();
  f.depth_mm.clear();
  if (points) f.derive_from_depth_m();
  if (!settings_.quantise) f.raw.clear();
}

void SimKinect::random_part(std::uint64_t seed, const hal::CameraIntrinsics& K,
                            FrameWork& w) const {
  const int W = K.width, H = K.height;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  const std::vector<float>& z = truth_.depth_m;
  FastNormal normal(seed);

  // cos θ of the incidence on the true surface at every pixel (kNoSurface where the normal is
  // unknown); θ itself is taken only where the model needs it.
  const std::vector<float>& cos_inc = cos_incidence_;
  const auto theta_at = [&](std::size_t i) {
    const float c = cos_inc[i];
    return c < 0.0f ? static_cast<float>(M_PI / 2) : std::acos(std::min(1.0f, c));
  };
  // Below this cos θ the angle itself matters: the grazing dropout or the axial noise's
  // steep term (θ > 60°); above it θ is smaller than both (margin 1e-4 for rounding).
  const float cos_needs_theta =
      static_cast<float>(std::max(0.5, settings_.grazing ? std::cos(settings_.max_incidence_rad)
                                                         : 0.5)) +
      1e-4f;
  const std::vector<std::uint8_t>& lit = lit_;

  const double rho = settings_.correlated ? settings_.correlated_fraction : 0.0;
  const bool use_corr = correlated_noise();
  if (use_corr && !settings_.static_pattern) {  // fresh each frame, from the frame's stream
    correlated_field(W, H, settings_.correlation_window_px, settings_.correlation_rows_px, normal,
                     w.white, w.tmp, w.corr);
  }
  const std::vector<float>& corr = settings_.static_pattern ? static_corr_ : w.corr;
  const double a_white = std::sqrt(1.0 - rho), a_corr = std::sqrt(rho);

  // The random part, in pixel order from the frame's one stream: each pixel the camera can
  // measure gets its depth taken a little off the pixel (lateral) and its axial error; NaN
  // where it measures nothing.
  std::vector<double>& noisy = w.noisy;
  noisy.assign(N, std::numeric_limits<double>::quiet_NaN());
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      double zi = z[i];
      if (!std::isfinite(zi)) continue;
      const double th = cos_inc[i] > cos_needs_theta ? 0.0 : theta_at(i);
      if (settings_.grazing && th > settings_.max_incidence_rad) continue;
      if (!lit[i]) continue;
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
          const double sl = kinect_lateral_sigma_px(std::min<double>(theta_at(i), 1.5));
          const int su = std::clamp(static_cast<int>(std::lround(u + sl * normal())), 0, W - 1);
          const int sv = std::clamp(static_cast<int>(std::lround(v + sl * normal())), 0, H - 1);
          zi = z[static_cast<std::size_t>(sv) * W + su];
          if (!std::isfinite(zi)) continue;
        }
      }
      if (settings_.axial_noise) {
        const double e = a_white * normal() + (use_corr ? a_corr * corr[i] : 0.0);
        zi += kinect_axial_sigma(zi, th) * e;
      }
      noisy[i] = zi;
    }
  }
}

void SimKinect::device_part(const hal::CameraIntrinsics& K, FrameWork& w,
                            hal::DepthFrame& f) const {
  const int W = K.width, H = K.height;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  const std::vector<double>& noisy = w.noisy;
  // The device's own part, pixel by pixel (no randomness: rows in parallel): the static
  // distortion, the disparity quantisation and the range gate.
  const DepthCameraTruth& truth = world_->depth_camera_truth();
  const bool distort = settings_.distortion && truth.distortion_m != 0.0;
  const double bf8 = 8.0 * settings_.baseline_m * K.fx;
  f.intrinsics = settings_.intrinsics;  // what the device reports
  f.depth_m.assign(N, 0.0f);
  f.valid.assign(N, 0);
  f.raw.assign(N, 2047);
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (std::isnan(noisy[i])) continue;
      double zi = noisy[i];
      if (distort) zi += kinect_distortion_m(truth, K, u, v, zi);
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
    for (int pass = 0; pass < settings_.erosion_px; ++pass) erode_valid(W, H, f, w.valid_copy);
  }
}

}  // namespace tracetwin::sim
