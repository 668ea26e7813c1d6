// The simulated Kinect v1 (REFERENCE.md §2; thesis §2.2, §5): depth through EGL and the error
// model, against the scene's geometry.
#include <gtest/gtest.h>

#include <cmath>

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
  // projector sits at the camera's −x, so the floor just past the box's +x edge is unlit:
  // a band of f·b·(1/z_front − 1/z_back) = 7.8 px.
  auto w = scene();
  place(*w, Eigen::Vector3d(0, 0, 0.8), -Eigen::Vector3d::UnitZ());
  sim::KinectSettings s;
  s.erosion = false;  // measure the shadow itself
  s.lateral_noise = false;
  sim::SimKinect k(w, s);
  const hal::DepthFrame d = k.capture();
  const double expected = 580.0 * 0.075 * (1.0 / 0.7 - 1.0 / 0.8);
  // Along the middle rows, from the box's right edge (x = 0.1 m at z 0.7: u = 319.5 + 82.9)
  // count the invalid pixels before the floor becomes valid.
  double band_sum = 0.0;
  int rows = 0;
  for (int v = 200; v < 280; ++v) {
    int u = 320;
    while (u < 640 && d.valid[v * 640 + u] && d.depth_m[v * 640 + u] < 0.75) ++u;  // the box top
    const int start = u;
    while (u < 640 && !d.valid[v * 640 + u]) ++u;
    band_sum += u - start;
    ++rows;
  }
  const double band = band_sum / rows;
  // And nothing of the kind on the −x side, toward the projector.
  int left_invalid = 0;
  for (int u = 319 - 83 - 12; u < 319 - 83 - 2; ++u) left_invalid += d.valid[240 * 640 + u] ? 0 : 1;
  std::cout << "shadow band " << band << " px (expected " << expected << " px); invalid on the "
            << "projector side: " << left_invalid << "\n";
  EXPECT_NEAR(band, expected, 2.0);
  EXPECT_LE(left_invalid, 1);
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
