// The simulated Kinect v1 (REFERENCE.md §2; thesis §2.2, §5): depth through EGL and the error
// model, against the scene's geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/face_boundary.hpp"
#include "tracetwin/core/scanning.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/world.hpp"

using namespace tracetwin;

namespace {
std::shared_ptr<sim::World> scene(std::uint64_t seed = 1) {
  sim::WorldConfig c;
  c.cell_model = std::string(TRACETWIN_TEST_DATA) + "/kinect_scene.xml";
  c.seed = seed;
  return std::make_shared<sim::World>(c);
}

// The camera at `pos` looking along `forward` (hal frame: z forward, y down).
void place(sim::World& w, const Eigen::Vector3d& pos, const Eigen::Vector3d& forward,
           const Eigen::Vector3d& right_hint = Eigen::Vector3d::UnitX()) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d y = z.cross(right_hint).normalized();  // down in the image
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = pos;
  T.linear() << x, y, z;
  w.set_mocap_pose(w.body_id("kinect"), T);
}

double nguyen(double z) {
  return sim::kinect_axial_sigma(z, 0.0);
}
}  // namespace

TEST(SimKinect, PlaneFacingTheCameraMatchesTheNoiseModel) {
  for (double h : {0.6, 1.0}) {
    auto w = scene();
    place(*w, Eigen::Vector3d(6, 6, h), -Eigen::Vector3d::UnitZ());
    sim::SimKinect k(w, sim::KinectSettings{});
    const int frames = 40;
    const std::size_t N = 640 * 480;
    std::vector<double> sum(N, 0.0), sum2(N, 0.0);
    std::vector<int> count(N, 0);
    double err_sum = 0.0;
    std::size_t err_n = 0, off_grid = 0;
    const double bf8 = 8.0 * 0.075 * 580.0;
    for (int f = 0; f < frames; ++f) {
      const hal::DepthFrame d = k.capture();
      for (std::size_t i = 0; i < N; ++i) {
        if (!d.valid[i]) continue;
        const double z = d.depth_m[i];
        sum[i] += z;
        sum2[i] += z * z;
        ++count[i];
        err_sum += z - h;
        ++err_n;
        const double kd = 1090.0 - bf8 / z;
        if (std::abs(kd - std::round(kd)) > 2e-3 || d.raw[i] != std::lround(kd)) ++off_grid;
      }
    }
    double var_sum = 0.0;
    int var_n = 0;
    for (std::size_t i = 0; i < N; ++i) {
      if (count[i] < frames) continue;
      const double m = sum[i] / count[i];
      var_sum += sum2[i] / count[i] - m * m;
      ++var_n;
    }
    const double sigma = std::sqrt(var_sum / var_n * frames / (frames - 1.0));
    const double mean_err = err_sum / err_n;
    std::cout << "plane at " << h << " m: valid " << err_n / double(frames * N) * 100
              << " %, mean error " << mean_err * 1e3 << " mm, per-pixel sigma " << sigma * 1e3
              << " mm (Nguyen " << nguyen(h) * 1e3 << " mm)\n";
    EXPECT_GT(err_n, 0.9 * frames * N);
    EXPECT_LT(std::abs(mean_err), h < 0.8 ? 1e-3 : 3e-3);
    EXPECT_NEAR(sigma, nguyen(h), 0.25 * nguyen(h));
    EXPECT_EQ(off_grid, 0u) << "every depth is on the raw-count grid";
  }
}

TEST(SimKinect, ProjectorShadowBesideABox) {
  // Camera 0.8 m above the floor over the 100 mm box: z_front 0.7 m, z_back 0.8 m. The
  // projector sits at the camera's +x (facing a Kinect v1 it is the leftmost lens), so the floor
  // just past the box's −x edge is unlit: a band of f·b·(1/z_front − 1/z_back) = 7.8 px. On the
  // +x side, toward the projector, block matching fails within half its 9-px window of the step:
  // 4 px. Real Kinect v1 frames: 7-10 px invalid on one side of a foreground object, 4-5 px on
  // the other (the issue tracker's measurement on a public Kinect v1 RGB-D benchmark).
  auto w = scene();
  place(*w, Eigen::Vector3d(0, 0, 0.8), -Eigen::Vector3d::UnitZ());
  sim::KinectSettings s;
  s.erosion = false;  // measure the shadow itself
  s.lateral_noise = false;
  s.step_margin = true;
  sim::SimKinect k(w, s);
  const hal::DepthFrame d = k.capture();
  const double expected = 580.0 * 0.075 * (1.0 / 0.7 - 1.0 / 0.8);
  // Along the middle rows, from the box's left edge (x = −0.1 m at z 0.7: u = 319.5 − 82.9)
  // and from its right edge (u = 319.5 + 82.9), the invalid pixels before the floor is valid.
  double left_sum = 0.0, right_sum = 0.0;
  int rows = 0;
  for (int v = 200; v < 280; ++v) {
    int u = 319;
    while (u >= 0 && d.valid[v * 640 + u] && d.depth_m[v * 640 + u] < 0.75) --u;  // the box top
    int start = u;
    while (u >= 0 && !d.valid[v * 640 + u]) --u;
    left_sum += start - u;
    u = 320;
    while (u < 640 && d.valid[v * 640 + u] && d.depth_m[v * 640 + u] < 0.75) ++u;
    start = u;
    while (u < 640 && !d.valid[v * 640 + u]) ++u;
    right_sum += u - start;
    ++rows;
  }
  const double left = left_sum / rows, right = right_sum / rows;
  std::cout << "shadow band " << left << " px on the −x side (expected " << expected
            << " px); " << right << " px on the projector's side (expected 4)\n";
  EXPECT_NEAR(left, expected, 2.0);
  EXPECT_NEAR(right, 4.0, 1.0);
  s.step_margin = false;
  sim::SimKinect bare(w, s);
  const hal::DepthFrame e = bare.capture();
  int invalid = 0;
  for (int u = 319 + 83 + 1; u < 319 + 83 + 8; ++u) invalid += e.valid[240 * 640 + u] ? 0 : 1;
  EXPECT_LE(invalid, 1) << "without the matching window's margin the projector's side is valid";
}

namespace {
// Lag-1 correlation of an image's valid residuals along rows (du = 1) or across (dv = 1).
double lag1(const std::vector<double>& r, const std::vector<char>& ok, int du, int dv) {
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (int v = 40; v + dv < 440; ++v)
    for (int u = 40; u + du < 600; ++u) {
      const int i = v * 640 + u, j = (v + dv) * 640 + u + du;
      if (!ok[i] || !ok[j]) continue;
      sxy += r[i] * r[j];
      sxx += r[i] * r[i];
      syy += r[j] * r[j];
    }
  return sxy / std::sqrt(sxx * syy);
}
}  // namespace

TEST(SimKinect, NoiseIsCorrelatedLongerAlongRowsThanAcross) {
  // A plane 0.6 m away facing the camera, one frame, no quantisation (a white part of its own).
  // Real Kinect v1 plane residuals: lag-1 correlation 0.67 along rows (the disparity direction),
  // 0.48 across (the issue tracker's measurement on a public Kinect v1 RGB-D benchmark). The
  // model: a share ρ = 0.7 of the variance averaged over 9 × 3 px: ρ·8/9 = 0.62, ρ·2/3 = 0.47.
  auto w = scene();
  place(*w, Eigen::Vector3d(6, 6, 0.6), -Eigen::Vector3d::UnitZ());
  sim::KinectSettings s;
  s.quantise = false;
  s.correlated_fraction = 0.7;
  s.correlation_rows_px = 3;
  sim::SimKinect k(w, s);
  const hal::DepthFrame d = k.capture();
  std::vector<double> r(640 * 480, 0.0);
  std::vector<char> ok(640 * 480, 0);
  for (std::size_t i = 0; i < r.size(); ++i)
    if (d.valid[i]) r[i] = d.depth_m[i] - 0.6, ok[i] = 1;
  const double along = lag1(r, ok, 1, 0), across = lag1(r, ok, 0, 1);
  std::cout << "lag-1 correlation along rows " << along << ", across " << across << "\n";
  EXPECT_NEAR(along, 0.7 * 8.0 / 9.0, 0.05);
  EXPECT_NEAR(across, 0.7 * 2.0 / 3.0, 0.05);
}

TEST(SimKinect, AveragingFramesKeepsTheStaticPartAndLosesThePerFrameNoise) {
  // A static plane 0.6 m away, 50 frames averaged, with the dot-pattern error static and the
  // device's distortion (1 mm at 0.6 m in the corners, REFERENCE.md section 8): the mean keeps
  // the distortion and the correlated share ρ of the noise; the frame-to-frame spread is the
  // white share only.
  auto w = scene();
  sim::DepthCameraTruth t;
  t.distortion_m = 1e-3;
  w->set_depth_camera_truth(t);
  place(*w, Eigen::Vector3d(6, 6, 0.6), -Eigen::Vector3d::UnitZ());
  sim::KinectSettings s;
  s.static_pattern = true;
  s.quantise = false;
  s.correlated_fraction = 0.7;
  s.correlation_rows_px = 3;
  sim::SimKinect k(w, s);
  const int frames = 50;
  const std::size_t N = 640 * 480;
  std::vector<double> sum(N, 0.0), sum2(N, 0.0);
  std::vector<int> count(N, 0);
  for (int f = 0; f < frames; ++f) {
    const hal::DepthFrame d = k.capture();
    for (std::size_t i = 0; i < N; ++i)
      if (d.valid[i]) sum[i] += d.depth_m[i], sum2[i] += d.depth_m[i] * d.depth_m[i], ++count[i];
  }
  const double sigma = nguyen(0.6), rho = s.correlated_fraction;
  double temporal = 0.0, spatial = 0.0, corner = 0.0, centre = 0.0;
  int n = 0, nc = 0, nm = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * 640 + u;
      if (count[i] < frames) continue;
      const double m = sum[i] / frames;
      temporal += (sum2[i] / frames - m * m) * frames / (frames - 1.0);
      const double distortion = sim::kinect_distortion_m(t, s.intrinsics, u, v, 0.6);
      spatial += (m - 0.6 - distortion) * (m - 0.6 - distortion);
      ++n;
      if (std::hypot(u - 319.5, v - 239.5) > 370.0) corner += m - 0.6, ++nc;
      if (std::hypot(u - 319.5, v - 239.5) < 40.0) centre += m - 0.6, ++nm;
    }
  temporal = std::sqrt(temporal / n);
  spatial = std::sqrt(spatial / n);
  corner /= nc;
  centre /= nm;
  std::cout << "50 frames: per-frame spread " << temporal * 1e3 << " mm (white share "
            << std::sqrt(1 - rho) * sigma * 1e3 << "), static residual " << spatial * 1e3
            << " mm (correlated share " << std::sqrt(rho) * sigma * 1e3 << "), corners − centre "
            << (corner - centre) * 1e3 << " mm\n";
  EXPECT_NEAR(temporal, std::sqrt(1 - rho) * sigma, 0.1 * sigma);
  EXPECT_NEAR(spatial, std::sqrt(rho) * sigma, 0.15 * sigma);
  // the ring beyond 370 px from the centre averages ρ²/ρ_corner² ≈ 0.93 of the corner value
  EXPECT_NEAR(corner - centre, 0.93e-3, 0.15e-3);
}

TEST(SimKinect, GrazingSurfacesAndTooCloseSurfacesDropOut) {
  // The floor seen at 82° from its normal in the image centre: invalid there; at 45° valid.
  for (double incidence_deg : {82.0, 45.0}) {
    auto w = scene();
    const double a = incidence_deg * M_PI / 180.0, dist = 0.9;
    const Eigen::Vector3d target(6, 6, 0), dir(std::sin(a), 0.0, -std::cos(a));
    place(*w, target - dist * dir, dir, Eigen::Vector3d::UnitY());
    sim::SimKinect k(w, sim::KinectSettings{});
    const hal::DepthFrame d = k.capture();
    int valid = 0, n = 0;
    for (int v = 230; v < 250; ++v)
      for (int u = 300; u < 340; ++u, ++n) valid += d.valid[v * 640 + u];
    std::cout << "incidence " << incidence_deg << "°: " << valid << "/" << n << " valid\n";
    if (incidence_deg > 80) {
      EXPECT_EQ(valid, 0);
    } else {
      EXPECT_GT(valid, 0.95 * n);
    }
  }
  auto w = scene();
  place(*w, Eigen::Vector3d(6, 6, 0.45), -Eigen::Vector3d::UnitZ());
  sim::SimKinect k(w, sim::KinectSettings{});
  const hal::DepthFrame d = k.capture();
  EXPECT_TRUE(d.points.empty()) << "everything nearer than 0.5 m is invalid";
  for (auto r : d.raw) ASSERT_EQ(r, 2047);
}

TEST(SimKinect, CloudOfABoxLiesOnItsFacesWithinThreeSigma) {
  auto w = scene();
  place(*w, Eigen::Vector3d(0.35, -0.3, 0.75),
        Eigen::Vector3d(0, 0, 0.05) - Eigen::Vector3d(0.35, -0.3, 0.75));
  sim::SimKinect k(w, sim::KinectSettings{});
  const hal::DepthFrame d = k.capture();
  const Eigen::Isometry3d T = k.T_world_camera();
  int on_box = 0, within = 0;
  for (std::size_t i = 0; i < d.points.size(); ++i) {
    const Eigen::Vector3d p = T * d.points[i];
    if (p.z() < 0.01) continue;  // the floor
    // Distance to the box surface (|x|, |y| <= 0.1, 0 <= z <= 0.1).
    const Eigen::Vector3d q =
        (p - Eigen::Vector3d(0, 0, 0.05)).cwiseAbs() - Eigen::Vector3d(0.1, 0.1, 0.05);
    const double dist = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    const double z = d.points[i].z();
    // The face the point belongs to (the largest component of q) gives the normal, hence the
    // incidence θ; the bound is 3σz(z, θ) plus half a raw count (the quantisation step).
    int axis = 0;
    q.maxCoeff(&axis);
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n[axis] = (p - Eigen::Vector3d(0, 0, 0.05))[axis] > 0 ? 1.0 : -1.0;
    const Eigen::Vector3d ray = (p - T.translation()).normalized();
    const double theta = std::acos(std::min(1.0, std::abs(ray.dot(n))));
    const double bound = 3.0 * sim::kinect_axial_sigma(z, theta) + 0.5 * z * z / 348.0;
    ++on_box;
    if (std::abs(dist) <= bound) ++within;
  }
  std::cout << "box cloud: " << on_box << " points, " << within << " within 3σ\n";
  EXPECT_GT(on_box, 5000);
  // 3σ holds for 99.7 % of normal draws; edge pixels whose depth came from a neighbour
  // (lateral noise) may fall outside, so allow a little more.
  EXPECT_GE(within, 0.99 * on_box);
}

TEST(SimKinect, SameSeedSameFramesOtherSeedOtherNoise) {
  auto run = [](std::uint64_t seed) {
    auto w = scene(seed);
    place(*w, Eigen::Vector3d(0.2, 0.1, 0.9), -Eigen::Vector3d::UnitZ());
    sim::SimKinect k(w, sim::KinectSettings{});
    k.capture();
    return k.capture();
  };
  const hal::DepthFrame a = run(5), b = run(5), c = run(6);
  EXPECT_EQ(a.depth_mm, b.depth_mm);
  EXPECT_EQ(a.raw, b.raw);
  EXPECT_NE(a.depth_mm, c.depth_mm);
}

TEST(SimKinect, FramesTakenInABatchAreTheFramesTakenOneByOne) {
  // capture_depths computes two frames' error model at once: the same frames as capture_depth
  // one after the other, with the correlated field fresh each frame or static, across a move of
  // the camera in the middle of a batch, on the simulated clock (a new render and a new static
  // pattern while a frame waits for its pair).
  for (const bool static_pattern : {false, true}) {
    sim::KinectSettings s;
    s.static_pattern = s.step_margin = static_pattern;
    auto frames = [&](bool batched) {
      auto w = scene(3);
      place(*w, Eigen::Vector3d(0.2, 0.1, 0.9), -Eigen::Vector3d::UnitZ());
      sim::SimKinect k(w, s);
      bool moved = false;  // between the third and the fourth frame (at 1/30 s, 2/30 s, ...)
      w->add_hook([&moved](sim::World& world) {
        if (moved || world.time() < 0.115) return;
        moved = true;
        place(world, Eigen::Vector3d(0.25, 0.1, 0.85), -Eigen::Vector3d::UnitZ());
      });
      std::vector<hal::DepthFrame> out;
      auto take = [&](const hal::DepthFrame& f) { out.push_back(f); };
      if (batched) {
        k.capture_depths(7, take);
      } else {
        for (int n = 0; n < 7; ++n) take(k.capture_depth());
      }
      return out;
    };
    const auto one = frames(false), batch = frames(true);
    ASSERT_EQ(batch.size(), one.size());
    for (std::size_t n = 0; n < one.size(); ++n) {
      EXPECT_EQ(batch[n].time_s, one[n].time_s) << "frame " << n;
      EXPECT_EQ(batch[n].depth_m, one[n].depth_m) << "frame " << n << (static_pattern ? " static" : "");
      EXPECT_EQ(batch[n].valid, one[n].valid) << "frame " << n;
      EXPECT_EQ(batch[n].raw, one[n].raw) << "frame " << n;
    }
    EXPECT_NE(one[0].depth_m, one[1].depth_m);  // frames of their own
    EXPECT_NE(one[2].depth_m, one[4].depth_m);  // the move was seen
  }
}

TEST(SimKinect, SettingsAreValidated) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string(
      "camera:\n  fx: 580\n  fy: 575\n  features: {shadow: false, sparkle: true}\n", "k.yaml", d);
  const auto s = sim::load_kinect_settings(root.section("camera"));
  EXPECT_FALSE(s.shadow);
  ASSERT_EQ(d->issues().size(), 2u);
  EXPECT_EQ(d->issues()[0].field, "camera.fy");
  EXPECT_EQ(d->issues()[1].field, "camera.features.sparkle");
}

TEST(SimKinect, AStillViewReusesItsRenderAndAMovedOneIsRenderedAgain) {
  // A camera held still over a still scene renders the same depth each frame, so the render is
  // kept; a move the depth buffer can show (1 µm along the view at 0.8 m: float depths there
  // resolve ~0.06 µm) is rendered again, a sub-nanometre drift is not.
  auto w = scene();
  const Eigen::Vector3d at(0, 0, 0.8);
  place(*w, at, -Eigen::Vector3d::UnitZ());
  sim::SimKinect k(w, sim::KinectSettings{});
  k.capture();
  const std::vector<float> first = k.last_true_depth().depth_m;
  k.capture();
  EXPECT_EQ(k.last_true_depth().depth_m, first);
  place(*w, at + Eigen::Vector3d(0, 0, 0.5e-9), -Eigen::Vector3d::UnitZ());
  k.capture();
  EXPECT_EQ(k.last_true_depth().depth_m, first) << "a drift far below the buffer's resolution";
  place(*w, at + Eigen::Vector3d(0, 0, 1e-6), -Eigen::Vector3d::UnitZ());
  k.capture();
  const std::vector<float>& moved = k.last_true_depth().depth_m;
  int deeper = 0, finite = 0;
  for (std::size_t i = 0; i < first.size(); ++i) {
    if (!std::isfinite(first[i])) continue;
    ++finite;
    deeper += moved[i] > first[i];
  }
  EXPECT_GT(deeper, finite / 2) << "1 µm up: most of the scene a little farther";
}

// Where a face ends at a step the camera cannot see down (the box's walls, all facing away from
// a camera above its middle), face_boundary_points puts the edge on the face's plane and inside
// the true edge by less than two point spacings on each of the four sides (the projector on one
// side, rows and columns across the others), as the pipeline scans: 15 frames averaged, the
// default cloud processing at the pixel footprint's voxel. Measured: 1.3-1.4 spacings inside
// here (1.3 mm); 0.7-1.9 mm over views tilted up to 35 deg or aimed elsewhere: the pixels a
// step loses depend on the view, which is why the boundary is not on by default.
TEST(SimKinect, TheEdgeWhereAScannedFaceEndsIsTheBoxsEdge) {
  auto w = scene(3);
  const double standoff = 0.55;
  place(*w, Eigen::Vector3d(0, 0, 0.1 + standoff), -Eigen::Vector3d::UnitZ());
  sim::SimKinect k(w, sim::KinectSettings{});
  const hal::DepthFrame d = core::capture_averaged(k, 15);
  const Eigen::Isometry3d T = k.T_world_camera();
  core::Points cloud;
  for (const auto& p : d.points) cloud.push_back(T * p);
  core::CloudParams cp;
  cp.voxel_m = standoff / 580.0;
  // Each side's top edge, as a hand would trace it: 1.5 mm inside it, 120 mm long.
  for (int side = 0; side < 4; ++side) {
    const Eigen::Vector3d out = Eigen::AngleAxisd(side * M_PI / 2, Eigen::Vector3d::UnitZ()) *
                                Eigen::Vector3d::UnitX();
    const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(out);
    core::Points path;
    for (int i = 0; i <= 120; ++i)
      path.push_back(0.0985 * out + (i - 60) * 1e-3 * along + Eigen::Vector3d(0, 0, 0.1));
    const core::SurfaceCloud sc = core::process_cloud(cloud, T.translation(), path, cp);
    core::FaceBoundaryParams bp;
    bp.enabled = true;
    const core::FaceBoundary b = core::face_boundary_points(path, sc, {}, bp);
    ASSERT_GT(b.points.size(), 100u) << "side " << side;
    std::vector<double> across, height;
    for (const auto& p : b.points) {
      across.push_back(p.dot(out) - 0.1);
      height.push_back(p.z() - 0.1);
    }
    const double a = core::median(across), h = core::median(height);
    std::cout << "side " << side << ": the edge " << 1e3 * a << " mm beyond the box's, "
              << 1e3 * h << " mm above, spacing " << 1e3 * b.spacing_m << " mm\n";
    EXPECT_LT(a, 0.0) << "side " << side;
    EXPECT_GT(a, -2.0 * b.spacing_m) << "side " << side;
    EXPECT_LT(std::abs(h), 0.5e-3) << "side " << side;
  }
}
