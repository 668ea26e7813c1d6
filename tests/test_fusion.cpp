// Registration and surface-assisted reconstruction (thesis §6.4–§6.5, paper §IV).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "path_curves.hpp"
#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/path.hpp"
#include "tracetwin/core/registration.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/rigid_fit.hpp"

using namespace tracetwin;
using namespace tracetwin::testing;
using Eigen::Vector3d;

TEST(Registration, HornMatchesKabschAndIsExact) {
  std::mt19937_64 rng(1);
  const Eigen::Isometry3d T = random_pose(rng);
  std::normal_distribution<double> n(0.0, 0.1);
  core::Points a, b;
  for (int i = 0; i < 20; ++i) {
    a.emplace_back(n(rng), n(rng), n(rng));
    b.push_back(T * a.back());
  }
  const Eigen::Isometry3d H = core::horn_fit(a, b);
  EXPECT_LT(hal::position_distance(H, T), 1e-12);
  EXPECT_LT(hal::rotation_distance(H, T), 1e-12);
  EXPECT_LT(hal::rotation_distance(H, hal::rigid_fit(a, b)), 1e-12);
}

namespace {
// The paper's §IV set-up: a slab whose top edge curves in the plane, y = g(x) =
// 20 mm · sin(2πx / 200 mm), x in ±100 mm; the top face (z = 0) lies at y < g(x), the side
// face (y = g(x)) below it. "Model scale" taken as the 50 mm feature size: the surface noise
// is 2 % of it (σ 1 mm, white); the path's is coloured (hand-like, 1.5 mm RMS).
double g(double x) {
  return 0.02 * std::sin(2 * M_PI * x / 0.2);
}
core::Points true_edge() {
  core::Points p;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 0.5e-3) p.emplace_back(x, g(x), 0.0);
  return p;
}
core::Points surface(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1e-3);
  core::Points s;
  for (double x = -0.11; x <= 0.11; x += 1.5e-3) {
    for (double d = 0.0; d <= 0.05; d += 1.5e-3)
      s.emplace_back(x + n(rng), g(x) - d + n(rng), n(rng));
    for (double z = -1.5e-3; z >= -0.04; z -= 1.5e-3)
      s.emplace_back(x + n(rng), g(x) + n(rng), z + n(rng));
  }
  return s;
}
double error_sum(const core::Points& p, const core::Points& truth) {
  const auto d = core::distances_to_polyline(p, truth);
  double s = 0.0;
  for (double x : d.distances_m) s += x;
  return s;
}
}  // namespace

TEST(Fusion, PaperSectionFourEdgeInformationBeatsPathSmoothing) {
  std::mt19937_64 rng(4);
  const core::Points truth = true_edge();
  const core::Points scan = surface(rng);
  // The demonstrated path: the edge with coloured noise, a little off (2 mm, 1°) as a
  // tracker-to-scanner misalignment would leave it.
  core::Points path =
      core::resample(add_hand_noise(truth, 1.5e-3, 0.05e-3, rng, 10e-3, 40e-3), 1.5e-3);
  const Eigen::Isometry3d off = Eigen::Translation3d(0.0, 0.0015, 0.0012) *
                                Eigen::AngleAxisd(M_PI / 180.0, Vector3d::UnitZ());
  for (auto& p : path) p = off * p;
  // The scan: cropped, cleaned, MLS normals, curvature, edges.
  const core::SurfaceCloud cloud =
      core::process_cloud(scan, Vector3d(0, -0.3, 0.3), path, core::CloudParams{});
  const core::Points edges = core::corner_points(cloud, 8e-3);
  ASSERT_GT(edges.size(), 50u);
  // Register the path to the edge points (ICP from several starts).
  const core::PathRegistration reg = core::register_path(path, edges, core::RegistrationParams{});
  core::Points aligned;
  for (const auto& p : path) aligned.push_back(reg.T * p);
  core::SurfaceReconstructParams rp;
  rp.alpha = 1.0;
  const core::Points r1 = core::reconstruct_with_surface(aligned, edges, cloud.points, rp);
  rp.alpha = 0.0;
  const core::Points r0 = core::reconstruct_with_surface(aligned, edges, cloud.points, rp);
  const double en = error_sum(aligned, truth), e1 = error_sum(r1, truth), e0 = error_sum(r0, truth);
  std::printf(
      "paper §IV: e0 (α = 0) %.3f, e1 (α = 1) %.3f, en (raw) %.3f  [sum of point errors, m]\n"
      "  ratios e0/en %.3f (paper 13.0/21.9 = %.3f), e1/en %.3f (paper 16.8/21.9 = %.3f);"
      " ICP rms %.2f mm from start %d of %d\n",
      e0, e1, en, e0 / en, 13.0 / 21.9, e1 / en, 16.8 / 21.9, reg.rms_m * 1e3, reg.best_start,
      reg.starts);
  // The paper: e0 13.0 < e1 16.8 < en 21.9. (Registered to the raw MLS edge band, which lies
  // ~2 mm inside the corner, the ratios were only 0.81 / 0.80; corner_points fixes that.)
  EXPECT_LT(e0, e1);
  EXPECT_LT(e1, en);
  EXPECT_LE(e0 / en, 13.0 / 21.9);
  EXPECT_LE(e1 / en, 16.8 / 21.9);
}

TEST(Fusion, BadInputIsAClearError) {
  const core::Points path = true_edge();
  EXPECT_THROW(core::register_path(path, {Vector3d::Zero()}, {}), core::StageError);
  EXPECT_THROW(
      core::register_path(path, {Vector3d(5, 5, 5), Vector3d(5, 5, 6), Vector3d(6, 5, 5)}, {}),
      core::StageError);
  EXPECT_THROW(core::reconstruct_with_surface(path, {}, {}, {}), core::StageError);
}
