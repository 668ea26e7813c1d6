// Registration and surface-assisted reconstruction (thesis §6.4–§6.5, paper §IV).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "box_scan.hpp"
#include "path_curves.hpp"
#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/fusion.hpp"
#include "tracetwin/core/path.hpp"
#include "tracetwin/core/path_ends.hpp"
#include "tracetwin/core/registration.hpp"
#include "tracetwin/hal/kinematics.hpp"
#include "tracetwin/hal/rigid_fit.hpp"

using namespace tracetwin;
using namespace tracetwin::testing;
using Eigen::Vector3d;

// The rigid fit every stage uses (Eigen::umeyama) recovers a transform exactly from
// noiseless pairs, and minimises the squared error with noise: any small turn or shift of its
// answer fits worse.
TEST(Registration, TheRigidFitIsExactAndLeastSquares) {
  std::mt19937_64 rng(1);
  const Eigen::Isometry3d T = random_pose(rng);
  std::normal_distribution<double> n(0.0, 0.1), noise(0.0, 1e-3);
  core::Points a, b, c;
  for (int i = 0; i < 20; ++i) {
    a.emplace_back(n(rng), n(rng), n(rng));
    b.push_back(T * a.back());
    c.push_back(b.back() + Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const Eigen::Isometry3d H = hal::rigid_fit(a, b);
  EXPECT_LT(hal::position_distance(H, T), 1e-12);
  EXPECT_LT(hal::rotation_distance(H, T), 1e-12);
  auto cost = [&](const Eigen::Isometry3d& F) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (F * a[i] - c[i]).squaredNorm();
    return s;
  };
  const Eigen::Isometry3d F = hal::rigid_fit(a, c);
  for (int axis = 0; axis < 3; ++axis) {
    for (double d : {-1e-4, 1e-4}) {
      Eigen::Isometry3d turned = F, shifted = F;
      turned.linear() = Eigen::AngleAxisd(d, Vector3d::Unit(axis)) * F.linear();
      shifted.translation() += d * Vector3d::Unit(axis);
      EXPECT_GT(cost(turned), cost(F));
      EXPECT_GT(cost(shifted), cost(F));
    }
  }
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

// One segment over the whole path, of `kind`, with its line or circle fitted to the path.
core::Segment whole_path_segment(const core::Points& path, core::SegmentClass kind) {
  core::Segment seg;
  seg.first = 0;
  seg.last = path.size() - 1;
  seg.kind = kind;
  if (kind == core::SegmentClass::Straight) seg.line = core::fit_line(path);
  if (kind == core::SegmentClass::CircularArc) seg.circle = core::fit_circle(path);
  return seg;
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
  const core::Points edges = core::corner_points(cloud, core::CloudParams{}.corner_radius_m);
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

namespace {
// Thesis Table 6.1's data sets, model scale L = 100 mm: a surface with Gaussian white noise of
// the given share of L, a path along its edge with coloured noise of 1 % of L (hand-like),
// turned 6° about (1, 1, 1) and shifted (4, −3, 2) mm off. MSE (mm²) of the registered path
// against the same noisy path put back exactly (the registration's own error).
struct DataSet {
  const char* name;
  double noise;  // share of L
  double thesis_d, thesis_l;
  core::Points surface, edge;
};
constexpr double kL = 0.1;
void add(core::Points& s, const Vector3d& p, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, sigma);
  s.push_back(p + Vector3d(n(rng), n(rng), n(rng)));
}
DataSet cylinder(std::mt19937_64& rng) {  // the top rim of a Ø100 mm cylinder, 270° of it
  DataSet d{"Cylinder", 0.01, 0.57, 0.59, {}, {}};
  const double R = 0.05, h = 1.5e-3, sg = d.noise * kL;
  for (double x = -R; x <= R; x += h)
    for (double y = -R; y <= R; y += h)
      if (x * x + y * y <= R * R) add(d.surface, Vector3d(x, y, 0), sg, rng);
  for (double a = 0; a < 2 * M_PI; a += h / R)
    for (double z = -h; z >= -0.04; z -= h)
      add(d.surface, Vector3d(R * std::cos(a), R * std::sin(a), z), sg, rng);
  for (double a = 0; a <= 1.5 * M_PI; a += 1.5e-3 / R)
    d.edge.emplace_back(R * std::cos(a), R * std::sin(a), 0.0);
  return d;
}
DataSet cube(std::mt19937_64& rng) {  // two perpendicular top edges of a 100 mm cube
  DataSet d{"Cube", 0.01, 0.26, 1.57, {}, {}};
  const double a = 0.05, h = 1.5e-3, sg = d.noise * kL;
  for (double x = -a; x <= a; x += h)
    for (double y = -a; y <= a; y += h) add(d.surface, Vector3d(x, y, a), sg, rng);
  for (double x = -a; x <= a; x += h)
    for (double z = -a; z < a; z += h) add(d.surface, Vector3d(x, -a, z), sg, rng);
  for (double y = -a; y <= a; y += h)
    for (double z = -a; z < a; z += h) add(d.surface, Vector3d(a, y, z), sg, rng);
  for (double x = -a + 5e-3; x < a; x += 1.5e-3) d.edge.emplace_back(x, -a, a);
  for (double y = -a; y <= a - 5e-3; y += 1.5e-3) d.edge.emplace_back(a, y, a);
  return d;
}
// A wavy top z = f(x, y) over y < g(x), a side face below the edge y = g(x).
double ff(double x, double y) {
  return 0.008 * std::sin(2 * M_PI * x / 0.15) * std::cos(2 * M_PI * y / 0.2);
}
double fg(double x) {
  return 0.015 * std::sin(2 * M_PI * x / 0.12);
}
DataSet freeform(double noise, double thesis_d, double thesis_l, std::mt19937_64& rng) {
  DataSet d{"Free form surface", noise, thesis_d, thesis_l, {}, {}};
  const double h = 1.5e-3, sg = noise * kL;
  for (double x = -0.06; x <= 0.06; x += h) {
    for (double y = fg(x); y >= fg(x) - 0.06; y -= h)
      add(d.surface, Vector3d(x, y, ff(x, y)), sg, rng);
    for (double z = ff(x, fg(x)) - h; z >= ff(x, fg(x)) - 0.04; z -= h)
      add(d.surface, Vector3d(x, fg(x), z), sg, rng);
  }
  for (double x = -0.05; x <= 0.05; x += 0.5e-3) d.edge.emplace_back(x, fg(x), ff(x, fg(x)));
  d.edge = core::resample(d.edge, 1.5e-3);
  return d;
}
}  // namespace

TEST(Fusion, ThesisTableSixOneDirectionAndLocationSpace) {
  std::mt19937_64 rng(61);
  std::vector<DataSet> sets;
  sets.push_back(cylinder(rng));
  sets.push_back(cube(rng));
  sets.push_back(freeform(0.02, 0.45, 1.22, rng));
  sets.push_back(freeform(0.05, 1.18, 2.17, rng));
  std::printf(
      "thesis Table 6.1 (MSE; thesis units unstated, ours mm² at L = 100 mm):\n"
      "  %-18s %5s | %7s %7s | %9s %9s %9s\n",
      "data set", "noise", "MSE_d", "MSE_l", "ours MSE0", "ours MSE_d", "ours MSE_l");
  for (auto& d : sets) {
    const core::Points noisy = add_hand_noise(d.edge, 0.01 * kL, 0.0, rng, 40e-3, 200e-3);
    const Vector3d c = core::pca(noisy).mean;
    const Eigen::Isometry3d off =
        Eigen::Translation3d(0.004, -0.003, 0.002) * Eigen::Translation3d(c) *
        Eigen::AngleAxisd(6.0 * M_PI / 180, Vector3d(1, 1, 1).normalized()) *
        Eigen::Translation3d(-c);
    core::Points path;
    for (const auto& p : noisy) path.push_back(off * p);
    core::CloudParams cp;
    cp.crop_radius_m = 0.04;
    const core::SurfaceCloud cloud =
        core::process_cloud(d.surface, Vector3d(0.3, -0.4, 0.6), path, cp);
    const core::Points edges = core::corner_points(cloud, cp.corner_radius_m);
    const auto dirs = core::edge_directions(cloud, 8e-3);
    auto mse = [&](const Eigen::Isometry3d& T) {
      double s = 0.0;
      for (std::size_t i = 0; i < path.size(); ++i) s += (T * path[i] - noisy[i]).squaredNorm();
      return s / static_cast<double>(path.size()) * 1e6;
    };
    core::RegistrationParams rp;
    rp.rotation_gain = 1.0;  // a 6° turn to recover: rigid whenever it fits better
    rp.max_turn_rad = M_PI;  // the thesis's experiment, not a calibrated cell's 1°
    const auto loc = core::register_path(path, edges, rp);
    const auto dir = core::register_path_directions(path, edges, dirs, rp);
    rp.direction_polish = false;
    const auto raw = core::register_path_directions(path, edges, dirs, rp);
    const double m0 = mse(Eigen::Isometry3d::Identity()), ml = mse(loc.T), md = mse(dir.T);
    std::printf("  %-18s %4.0f%% | %7.2f %7.2f | %9.2f %9.2f %9.2f  (direction only %.2f)\n",
                d.name, d.noise * 100, d.thesis_d, d.thesis_l, m0, md, ml, mse(raw.T));
    // Location space (multi-start ICP) registers every set. Direction space registers the cube
    // and the free-form edges; on the cylinder's rim it does not (it makes the MSE worse here,
    // where the thesis had 0.57): the rim's directions repeat all around it, and the rotation
    // about the axis that the directions cannot fix is not recovered by the polish either.
    EXPECT_LT(ml, 0.2 * m0) << d.name;
    if (std::string(d.name) != "Cylinder") {
      EXPECT_LT(md, 0.2 * m0) << d.name;
    }
  }
}

// Segment-wide fusion on a straight edge whose scanned corner points wander across it (a
// correlated depth error: ±1 mm, 60 mm wavelength, plus 0.2 mm white noise) and a registered
// path 0.5 mm off the edge. Local polynomials (r = 20 mm) follow the wander; one line through
// all the edge points averages it out: α = 0.5 halves the path's offset.
TEST(Fusion, SegmentFitAveragesTheScansWanderAlongALine) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  const Eigen::Isometry3d T = random_pose(rng);
  const Vector3d side = T.linear() * Vector3d::UnitY();
  core::Points path, edge, truth;
  for (double x = 0.0; x <= 0.24 + 1e-12; x += 1.5e-3) {
    truth.push_back(T * Vector3d(x, 0, 0));
    path.push_back(T * Vector3d(x, 0.5e-3, 0));
  }
  for (double x = -0.01; x <= 0.25; x += 0.25e-3)
    edge.push_back(T * Vector3d(x, 1e-3 * std::sin(2 * M_PI * x / 0.06) + n(rng), n(rng)));
  core::Segment seg = whole_path_segment(path, core::SegmentClass::Straight);
  core::SurfaceReconstructParams fp;
  fp.alpha = 0.5;  // path and surface alike: the fused line lies halfway
  const core::Points local = core::reconstruct_with_surface(path, edge, {}, fp);
  int fitted = -1;
  const core::Points fused = core::fuse_segments_with_edges(path, {seg}, edge, local, fp, &fitted);
  EXPECT_EQ(fitted, 1);
  auto max_err = [&](const core::Points& p) { return core::distances_to_polyline(p, truth).max_m; };
  EXPECT_GT(max_err(local), 0.6e-3);  // follows the wander (0.5 · 1 mm + 0.25 mm)
  // 0.25 mm (half the path's offset) and what is left of the wander in the line: a slope of
  // about A·λ/2π / (L²/12) = 2 mrad from four periods, ±0.12 mm at the ends after α.
  EXPECT_LT(max_err(fused), 0.4e-3);
  for (std::size_t i = 0; i < fused.size(); ++i)
    EXPECT_NEAR((fused[i] - truth[i]).dot(side), 0.25e-3, 0.15e-3) << i;
  // A segment with too few edge points near it keeps the local result.
  const core::Points far = core::fuse_segments_with_edges(
      path, {seg}, core::Points(edge.begin(), edge.begin() + 5), local, fp, &fitted);
  EXPECT_EQ(fitted, 0);
  for (std::size_t i = 0; i < far.size(); ++i) EXPECT_EQ(far[i], local[i]);
  // Curved segments are left to the local fusion.
  seg.kind = core::SegmentClass::Curved;
  core::fuse_segments_with_edges(path, {seg}, edge, local, fp, &fitted);
  EXPECT_EQ(fitted, 0);
}

// A circular segment whose edge points cover only part of it (the wall beyond never scanned):
// the circle fitted to them holds over that part; past it by more than r the path keeps its
// registered points, in between it blends. The edge points wander 0.4 mm across the rim, which
// sets the fitted circle's centre and radius off enough to run millimetres off if extrapolated.
TEST(Fusion, ACircleIsNotExtrapolatedBeyondItsEdgePoints) {
  std::mt19937_64 rng(12);
  const Eigen::Isometry3d T = random_pose(rng);
  const double R = 0.075;
  auto rim = [&](double a, double dr) {
    return T * Vector3d((R + dr) * std::cos(a), (R + dr) * std::sin(a), 0.0);
  };
  core::Points path, edge;
  for (double a = 0.0; a <= M_PI + 1e-9; a += 1.5e-3 / R) path.push_back(rim(a, 0.3e-3));
  const double covered = 0.55 * M_PI;  // the edge points stop here
  for (double a = 0.0; a <= covered; a += 0.25e-3 / R)
    edge.push_back(rim(a, 0.4e-3 * std::sin(2.0 * M_PI * a * R / 0.06)));
  const core::Segment seg = whole_path_segment(path, core::SegmentClass::CircularArc);
  core::SurfaceReconstructParams fp;
  const core::Points local = core::reconstruct_with_surface(path, edge, {}, fp);
  int fitted = -1;
  const core::Points fused = core::fuse_segments_with_edges(path, {seg}, edge, local, fp, &fitted);
  ASSERT_EQ(fitted, 1);
  double worst_covered = 0.0;
  int beyond = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const double arc = R * M_PI * static_cast<double>(i) / static_cast<double>(path.size() - 1);
    if (arc < covered * R - 1e-3) {
      // Where edge points are: moved toward the rim (the path lies 0.3 mm outside it).
      const double off = ((fused[i] - T.translation()).norm() - R) * 1e3;
      worst_covered = std::max(worst_covered, std::abs(off));
    } else if (arc > covered * R + fp.radius_m + 2e-3) {
      EXPECT_EQ(fused[i], path[i]) << i;
      ++beyond;
    }
  }
  std::printf("partly covered arc: worst radial error where covered %.3f mm, %d points kept\n",
              worst_covered, beyond);
  EXPECT_LT(worst_covered, 0.3);
  EXPECT_GT(beyond, 50);
}

// Where a scanned stretch of edge ends, the edge points within r of a path point may all lie on
// one side of it, over a millimetre or two: f_S, a quadratic through them, is not evaluated
// beyond their extent (cylinder_arc turned, seed 2: 12 points spanning 2 mm, evaluated 18 mm
// away, moved the path 26 mm). The path lies 0.3 mm off a straight edge; 12 edge points 0.25 mm
// wavy across it stop at x = 2 mm.
TEST(Fusion, AnEdgeStretchIsNotExtrapolatedPastItsEnd) {
  std::mt19937_64 rng(21);
  const Eigen::Isometry3d T = random_pose(rng);
  core::Points path, edge;
  for (double x = -0.06; x <= 0.06 + 1e-9; x += 1.5e-3) path.push_back(T * Vector3d(x, 0.3e-3, 0));
  for (int k = 0; k < 12; ++k) {
    const double x = -0.2e-3 * k;  // 0 .. -2.2 mm, beyond it no edge point
    edge.push_back(T * Vector3d(x, 0.25e-3 * std::sin(1.7 * k), 0.25e-3 * std::cos(2.3 * k)));
  }
  core::SurfaceReconstructParams fp;
  const core::Points local = core::reconstruct_with_surface(path, edge, {}, fp);
  double worst = 0.0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vector3d q = T.inverse() * local[i];
    worst = std::max(worst, std::hypot(q.y(), q.z()));
  }
  std::printf("edge stretch ending: worst distance from the edge line %.3f mm\n", worst * 1e3);
  EXPECT_LT(worst, 0.8e-3);  // the path's 0.3 mm and the points' 0.25 mm, never more
}

// A curved 3D edge (freeform_edge's: a wave in the front face's plane) and a path 1 mm off it
// across that plane, wandering slowly: eq. 6.13 moves the path within its own plane, the wave's,
// and leaves that error alone; edge_3d moves it (1 − α) of the way to the edge points' curve in
// both directions across the path.
TEST(Fusion, AcrossAPlanarCurvesPlaneThePathMovesToTheEdgeToo) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.1e-3);
  const Eigen::Isometry3d T = random_pose(rng);
  const double A = 0.015, k = 2.0 * M_PI / 0.16;
  auto wave = [&](double x, double off) {
    return T * Vector3d(x, off, A * std::sin(k * x));
  };
  core::Points truth, path, edge;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1.5e-3) {
    truth.push_back(wave(x, 0.0));
    path.push_back(wave(x, 1e-3 * std::cos(2.0 * M_PI * x / 0.2)));
  }
  for (double x = -0.11; x <= 0.11; x += 0.3e-3)
    edge.push_back(wave(x, 0.0) + T.linear() * Vector3d(n(rng), n(rng), n(rng)));
  auto across = [&](const core::Points& p) {
    double w = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) w = std::max(w, std::abs((T.inverse() * p[i]).y()));
    return w;
  };
  core::SurfaceReconstructParams fp;  // α 0.25
  const core::Points with = core::reconstruct_with_surface(path, edge, {}, fp);
  fp.edge_3d = false;
  const core::Points without = core::reconstruct_with_surface(path, edge, {}, fp);
  std::printf("across the wave's plane: path %.2f mm, eq. 6.13 %.2f mm, edge_3d %.2f mm\n",
              across(path) * 1e3, across(without) * 1e3, across(with) * 1e3);
  EXPECT_GT(across(without), 0.9e-3);  // eq. 6.13 cannot see it
  EXPECT_LT(across(with), 0.3e-3);     // α · 1 mm, and the points' noise
  EXPECT_LT(core::distances_to_polyline(with, truth).max_m, 0.4e-3);
}

// Along the wave slab's curved edge (edge points 0.1 mm noise), a path 0.4 mm off it with a
// slip mid-way: 3 mm off over 30 mm, more than the hand's noise explains (fusion.hand_error_mm).
// There the path keeps α (hand_error / 3 mm)^2 of its error, a few hundredths of a millimetre,
// not the α share (0.75 mm) it keeps with hand_error 0; away from the slip α holds.
TEST(Fusion, APathFarOffItsScannedEdgeKeepsLessOfItsError) {
  std::mt19937_64 rng(6);
  std::normal_distribution<double> n(0.0, 0.1e-3);
  const Eigen::Isometry3d T = random_pose(rng);
  const double A = 0.015, k = 2.0 * M_PI / 0.16;
  auto wave = [&](double x, double off) { return T * Vector3d(x, off, A * std::sin(k * x)); };
  core::Points path, edge;
  std::vector<double> x_of;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1.5e-3) {
    const bool slip = std::abs(x) < 0.015;
    path.push_back(wave(x, slip ? 3e-3 : 0.4e-3));
    x_of.push_back(x);
  }
  for (double x = -0.11; x <= 0.11; x += 0.3e-3)
    edge.push_back(wave(x, 0.0) + T.linear() * Vector3d(n(rng), n(rng), n(rng)));
  auto across = [&](const core::Points& p, bool in_slip) {
    double w = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (in_slip ? std::abs(x_of[i]) < 0.005
                  : std::abs(x_of[i]) > 0.04 && std::abs(x_of[i]) < 0.09)  // r past the slip
        w = std::max(w, std::abs((T.inverse() * p[i]).y()));
    return w;
  };
  core::SurfaceReconstructParams fp;
  const core::Points weighed = core::reconstruct_with_surface(path, edge, {}, fp);
  core::SurfaceReconstructParams fixed = fp;
  fixed.hand_error_m = 0.0;
  const core::Points same = core::reconstruct_with_surface(path, edge, {}, fixed);
  std::printf("slip 3 mm: keeps %.2f mm (alpha fixed: %.2f); elsewhere 0.4 mm: %.2f (%.2f)\n",
              across(weighed, true) * 1e3, across(same, true) * 1e3, across(weighed, false) * 1e3,
              across(same, false) * 1e3);
  EXPECT_LT(across(weighed, true), 0.2e-3);
  EXPECT_GT(across(same, true), 0.6e-3);
  EXPECT_NEAR(across(weighed, false), across(same, false), 0.05e-3);
}

// A gap in the corner points along an edge: the path points in it have edge points within 2r
// but too few within r, and their nearest surface points are the two faces' rounded band along
// the edge, not a face. They keep the path's own polynomial (projected onto the band as onto a
// face, freeform_edge's path went 1.7 mm off in a 45 mm gap).
TEST(Fusion, AGapInTheEdgePointsLeavesThePathAlone) {
  std::mt19937_64 rng(9);
  const Eigen::Isometry3d T = random_pose(rng);
  core::Points path, edge, surface;
  // The edge along x; the top face z = 0 for y > 0, the front face y = 0 for z < 0, rounded
  // over 3 mm as moving least squares leaves it.
  const double rr = 3e-3;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1e-3) {
    for (double u = 0.0; u <= 0.025; u += 1e-3) {
      surface.push_back(T * Vector3d(x, u + rr, 0.0));
      surface.push_back(T * Vector3d(x, 0.0, -u - rr));
    }
    for (double a = 0.0; a <= M_PI / 2 + 1e-9; a += M_PI / 12)
      surface.push_back(T * Vector3d(x, rr - rr * std::cos(a), -rr + rr * std::sin(a)));
    if (std::abs(x) > 0.03) edge.push_back(T * Vector3d(x, 0.0, 0.0));
  }
  for (double x = -0.09; x <= 0.09 + 1e-9; x += 1.5e-3)
    path.push_back(T * Vector3d(x, -0.6e-3, 0.4e-3));  // off the corner, straight
  core::SurfaceReconstructParams fp;
  const core::Points out = core::reconstruct_with_surface(path, edge, surface, fp);
  double moved_in_gap = 0.0;
  for (std::size_t i = 0; i < path.size(); ++i)
    if (std::abs((T.inverse() * path[i]).x()) < 0.01)
      moved_in_gap = std::max(moved_in_gap, (out[i] - path[i]).norm());
  std::printf("edge-point gap: the path moved at most %.4f mm in it\n", moved_in_gap * 1e3);
  EXPECT_LT(moved_in_gap, 1e-6);  // a straight path's own polynomial is the path
}

// Two straight legs at a right angle, the hand 1.2 mm past the corner along the first before it
// turns (and the break point there): projected onto the first leg's line that point stays
// 1.2 mm past the corner; it belongs on the second leg (cube_corner seed 2).
TEST(Fusion, APointPastACornerGoesOnTheOtherLeg) {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0.0, 0.1e-3);
  const Eigen::Isometry3d T = random_pose(rng);
  core::Points leg1, leg2, edge, truth;
  for (double x = -0.08; x <= 1e-9; x += 1.5e-3) leg1.push_back(T * Vector3d(x, 0.2e-3, 0));
  leg1.push_back(T * Vector3d(1.2e-3, 0.2e-3, 0));  // the overshoot, the break point
  for (double y = 1.5e-3; y <= 0.08 + 1e-9; y += 1.5e-3) leg2.push_back(T * Vector3d(-0.2e-3, y, 0));
  for (double x = -0.09; x <= 0.0; x += 0.3e-3) edge.push_back(T * Vector3d(x, n(rng), n(rng)));
  for (double y = 0.0; y <= 0.09; y += 0.3e-3) edge.push_back(T * Vector3d(n(rng), y, n(rng)));
  truth = {T * Vector3d(-0.09, 0, 0), T * Vector3d(0, 0, 0), T * Vector3d(0, 0.09, 0)};
  core::Points path = leg1;
  path.insert(path.end(), leg2.begin(), leg2.end());
  core::Segment a, b;
  a.first = 0, a.last = leg1.size() - 1, a.kind = core::SegmentClass::Straight;
  b.first = a.last, b.last = path.size() - 1, b.kind = core::SegmentClass::Straight;
  a.line = core::fit_line(path, a.first, a.last + 1);
  b.line = core::fit_line(path, b.first, b.last + 1);
  core::SurfaceReconstructParams fp;  // α 0.25
  int fitted = 0;
  const core::Points fused = core::fuse_segments_with_edges(path, {a, b}, edge, path, fp, &fitted);
  ASSERT_EQ(fitted, 2);
  const double worst = core::distances_to_polyline(fused, truth).max_m;
  std::printf("a point past a corner: worst %.3f mm (the path 1.2 mm there)\n", worst * 1e3);
  EXPECT_LT(worst, 0.4e-3);  // α · 1.2 mm, and the points' noise
}

// rotation_gain: the rigid ICP is kept only when it beats the translation-only one by the
// factor. A straight edge shifted by (1, −0.8, 0.5) mm with 0.4 mm noise on its corner points:
// translation only, and the shift recovered. A corner turned by 4°: the turn is real, the rigid
// fit wins by far more than half.
TEST(Registration, RotationOnlyWhenItPaysForItself) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n(0.0, 0.4e-3);
  const Eigen::Isometry3d T = random_pose(rng);
  core::Points edge, path;
  for (double x = 0.0; x <= 0.25; x += 0.5e-3) edge.push_back(T * Vector3d(x, n(rng), n(rng)));
  const Vector3d shift = T.linear() * Vector3d(1e-3, -0.8e-3, 0.5e-3);
  for (double x = 0.0; x <= 0.25; x += 1.5e-3) path.push_back(T * Vector3d(x, 0, 0) - shift);
  core::RegistrationParams rp;
  const auto r = core::register_path(path, edge, rp);
  EXPECT_FALSE(r.turned);
  EXPECT_LT(Eigen::AngleAxisd(r.T.linear()).angle(), 1e-12);
  // Across the line the shift is found (along it a line cannot tell).
  const Vector3d along = T.linear() * Vector3d::UnitX();
  const Vector3d found = r.T.translation(), want = shift;
  EXPECT_LT(((found - want) - (found - want).dot(along) * along).norm(), 0.1e-3);
  // Two perpendicular edges (a corner), turned about a point 50 mm off the corner: a
  // translation cannot undo a 4° turn (on an arc of a circle it could slide along it), and the
  // rigid fit pays for itself; it is kept only when max_turn_deg allows it (by default 1°:
  // beyond what the calibrations leave, a turn is a slide along an edge or a wrong match).
  core::Points arc_edge;
  auto corner = [&](double s) {
    return s < 0.12 ? Vector3d(s, 0, 0) : Vector3d(0.12, s - 0.12, 0);
  };
  for (double s = 0.0; s <= 0.24; s += 0.5e-3)
    arc_edge.push_back(T * corner(s) + Vector3d(n(rng), n(rng), n(rng)) * 0.5);
  auto turned_by = [&](double deg) {
    return Eigen::Isometry3d(Eigen::Translation3d(T * Vector3d(0.05, 0.05, 0)) *
                             Eigen::AngleAxisd(deg * M_PI / 180.0, T.linear().col(2)) *
                             Eigen::Translation3d(-(T * Vector3d(0.05, 0.05, 0))));
  };
  auto path_of = [&](const Eigen::Isometry3d& off) {
    core::Points out;
    for (double s = 0.0; s <= 0.24; s += 1.5e-3) out.push_back(off * (T * corner(s)));
    return out;
  };
  const Eigen::Isometry3d big_turn = turned_by(4.0);
  const auto rb = core::register_path(path_of(big_turn), arc_edge, rp);
  EXPECT_FALSE(rb.turned) << "a 4° turn is more than any calibration leaves";
  EXPECT_LT(Eigen::AngleAxisd(rb.T.linear()).angle(), 1e-12);
  core::RegistrationParams wide = rp;
  wide.max_turn_rad = 5.0 * M_PI / 180.0;
  const auto rc = core::register_path(path_of(big_turn), arc_edge, wide);
  EXPECT_TRUE(rc.turned);
  EXPECT_LT(rc.rms_m, 0.5 * rc.translation_rms_m);
  EXPECT_LT(hal::rotation_distance(rc.T, big_turn.inverse()), 0.3 * M_PI / 180.0);
}

TEST(Registration, AMoveNoCalibrationErrorExplainsIsRefused) {
  // A 300 mm straight path 1 m from the tracker's origin. The calibrations put path and scan
  // within a few mm: a 2 mm correction is applied (but more than calibrated pen and scanner
  // allow, so it names them suspect); a 124° turn (a wrong match) is refused with
  // the move named; a half turn about the path's own axis moves no point and is harmless.
  core::Points path;
  for (int i = 0; i <= 300; ++i) path.emplace_back(0.5 + 1e-3 * i, 0.8, 0.3);
  core::RegistrationParams p;
  core::PathRegistration small;
  small.T.translation() = Eigen::Vector3d(0.0, 2e-3, -1e-3);
  small.rms_m = 0.4e-3;
  const core::RegistrationVerdict sv = core::judge_registration(small, path, p);
  EXPECT_TRUE(sv.accepted);
  EXPECT_NE(sv.suspect.find("calibration is suspect"), std::string::npos) << sv.suspect;
  core::PathRegistration fine;  // 1 mm: within what calibrated pen and scanner leave
  fine.T.translation() = Eigen::Vector3d(0.0, 0.8e-3, -0.6e-3);
  fine.rms_m = 0.4e-3;
  const core::RegistrationVerdict fv = core::judge_registration(fine, path, p);
  EXPECT_TRUE(fv.accepted);
  EXPECT_TRUE(fv.suspect.empty()) << fv.suspect;
  core::PathRegistration wrong;
  const Eigen::Vector3d c(0.65, 0.8, 0.3);
  wrong.T.linear() = Eigen::AngleAxisd(124.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).matrix();
  wrong.T.translation() = c - wrong.T.linear() * c;
  wrong.rms_m = 0.4e-3;
  const core::RegistrationVerdict v = core::judge_registration(wrong, path, p);
  EXPECT_FALSE(v.accepted);
  EXPECT_GT(v.max_move_m, 0.2);
  EXPECT_NE(v.reason.find("more than the 10 mm"), std::string::npos) << v.reason;
  core::PathRegistration about_itself;
  about_itself.T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix();
  about_itself.T.translation() = c - about_itself.T.linear() * c;
  about_itself.rms_m = 0.4e-3;
  const core::RegistrationVerdict h = core::judge_registration(about_itself, path, p);
  EXPECT_TRUE(h.accepted) << h.reason;
  EXPECT_LT(h.max_move_m, 1e-9);
  core::PathRegistration loose = small;
  loose.rms_m = 2e-3;
  EXPECT_FALSE(core::judge_registration(loose, path, p).accepted);
}

// A line over a plate (paper §V, Fig. 6): the hand's height noise of 0.3 mm and, half way, the
// pen lifted 5 mm over 40 mm. The α share of the noise stays; the lift is beyond three of the
// heights' robust spread and goes back onto the face: at most 3 · 1.4826 · median|h| · α left.
TEST(Fusion, APenLiftedOffAFaceGoesBackOntoIt) {
  std::mt19937_64 rng(21);
  const Eigen::Isometry3d T = random_pose(rng);
  std::normal_distribution<double> noise(0.0, 0.3e-3), scan(0.0, 0.1e-3);  // scan: after MLS
  core::Points path, surface;
  for (double x = -0.12; x <= 0.12 + 1e-9; x += 1.5e-3)
    for (double y = -0.03; y <= 0.03 + 1e-9; y += 1.5e-3)
      surface.push_back(T * Vector3d(x, y, scan(rng)));
  auto lift = [](double x) {  // 5 mm over 40 mm with 5 mm ramps
    const double a = std::abs(x);
    return a < 0.015 ? 5e-3 : a < 0.02 ? 5e-3 * (0.02 - a) / 0.005 : 0.0;
  };
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1.5e-3)
    path.push_back(T * Vector3d(x, 0.0, lift(x) + noise(rng)));
  auto worst_height = [&](const core::SurfaceReconstructParams& fp) {
    double worst = 0.0;
    for (const auto& p : core::reconstruct_with_surface(path, {}, surface, fp))
      worst = std::max(worst, std::abs((T.inverse() * p).z()));
    return worst;
  };
  core::SurfaceReconstructParams fp;
  const double bounded = worst_height(fp);
  fp.face_noise_sigmas = 1e3;  // every height taken for noise
  const double unbounded = worst_height(fp);
  std::printf("a 5 mm lift after fusion: %.3f mm (all heights noise: %.3f mm)\n", bounded * 1e3,
              unbounded * 1e3);
  EXPECT_LT(bounded, 0.5e-3);
  EXPECT_GT(unbounded, 1.0e-3);  // α = 0.25 of the lift
}

// A path over the middle of the box's top runs over a face; along the top's back edge (the back
// face unscanned) it has the face on one side only; along the front edge, where the scanned
// front face meets the top, no plane.
TEST(Registration, APathOverAFaceIsToldFromOneAlongAnEdge) {
  std::mt19937_64 rng(4);
  const core::Points scan = box_scan(Vector3d(0.3, -0.5, 0.6), 0.3e-3, 0.0, rng);
  auto line_at = [](double y) {
    core::Points p;
    for (double x = -0.08; x <= 0.08 + 1e-9; x += 1.5e-3) p.emplace_back(x, y, 0.08);
    return p;
  };
  const double middle = core::share_over_face(line_at(0.0), scan, 20e-3);
  const double back = core::share_over_face(line_at(0.06), scan, 20e-3);
  const double front = core::share_over_face(line_at(-0.06), scan, 20e-3);
  std::printf("over a face: middle %.2f, back edge %.2f, front edge %.2f\n", middle, back, front);
  EXPECT_GT(middle, 0.95);
  EXPECT_LT(back, 0.05);
  EXPECT_LT(front, 0.05);
  EXPECT_THROW(core::share_over_face({Vector3d::Zero()}, scan, 20e-3), core::StageError);
}

// A half arc of a rim (the edge runs on past both its ends) that the registration moved 1 mm
// along its symmetry axis: both ends then run 1 mm past the hand's. They are put back at the
// hand's ends along the path (cut where the path passes their projection); a path moved the
// other way, short of the hand's ends, is lengthened along its end steps to them.
TEST(PathEnds, TheRegisteredEndsStayWhereTheHandsWere) {
  core::Points hand;
  const double r = 0.08;
  for (int i = 0; i <= 180; ++i) {
    const double a = -0.5 * M_PI + M_PI * i / 180.0;
    hand.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
  }
  for (const double shift : {-1e-3, 1e-3}) {
    core::Points moved;
    for (const auto& p : hand) moved.push_back(p + Vector3d(shift, 0.0, 0.0));
    const core::PathEnds e = core::keep_hand_ends(moved, hand);
    // Both ends at the hand's (0, -r) and (0, r), the moved path's length changed by the
    // 1 mm along each end's tangent: cut back when moved past them, lengthened when short.
    EXPECT_LT((e.path.front() - hand.front()).norm(), 0.05e-3) << shift;
    EXPECT_LT((e.path.back() - hand.back()).norm(), 0.05e-3) << shift;
    EXPECT_NEAR(core::polyline_length(e.path) - core::polyline_length(moved), 2.0 * shift, 0.05e-3)
        << shift;
    EXPECT_EQ(e.path.size() + e.first + e.trimmed_end, moved.size());
  }
  // Unmoved: unchanged.
  const core::PathEnds same = core::keep_hand_ends(hand, hand);
  EXPECT_EQ(same.first + same.trimmed_end, 0u);
  EXPECT_LT((same.path.front() - hand.front()).norm(), 1e-12);
}

// The corner points of an edge stop short of the part's corner (MLS rounds it; on the twin's
// parts 1.8-3.2 mm): here 2.5 mm. A hand that runs 2 mm past the corner is trimmed back to it
// (within the 3 mm allowance), one that falls off round the corner loses the fallen points,
// one that stops at the corner keeps every point, and an end with no edge near it is kept.
TEST(PathEnds, APathPastTheEndOfItsEdgeIsTrimmed) {
  std::mt19937_64 rng(8);
  const Eigen::Isometry3d T = random_pose(rng);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  core::Points edges;
  for (double x = -0.05; x <= 0.0975 + 1e-9; x += 1e-3)
    edges.push_back(T * Vector3d(x, n(rng), n(rng)));
  auto line = [&](double from, double to, double drop_after = 1.0) {
    core::Points p;
    for (double x = from; x <= to + 1e-9; x += 1.5e-3)
      p.push_back(T * Vector3d(x, 0.3e-3, x > drop_after ? -2.0 * (x - drop_after) : 0.0));
    return p;
  };
  auto local = [&](const Vector3d& x) { return T.inverse() * x; };
  const core::PathEndParams ep;
  const core::PathEnds past = core::trim_path_ends(line(-0.09, 0.102), edges, ep);
  const core::PathEnds at_end = core::trim_path_ends(line(-0.09, 0.0999), edges, ep);
  const core::PathEnds fallen = core::trim_path_ends(line(-0.09, 0.1005, 0.0975), edges, ep);
  core::PathEndParams off = ep;
  off.trim = false;
  const core::PathEnds untrimmed = core::trim_path_ends(line(-0.09, 0.102), edges, off);
  std::printf("2 mm past: ends at %.2f mm (corner at 100), %zu trimmed; at the corner: %zu "
              "trimmed; fallen off: ends %.2f mm low, %zu trimmed; no edge near the start: %zu\n",
              local(past.path.back()).x() * 1e3, past.trimmed_end, at_end.trimmed_end,
              -local(fallen.path.back()).z() * 1e3, fallen.trimmed_end, past.first);
  EXPECT_GE(past.trimmed_end, 1u);
  EXPECT_LE(local(past.path.back()).x(), 0.1005 + 1e-9);
  EXPECT_GE(local(past.path.back()).x(), 0.0985);
  EXPECT_EQ(at_end.trimmed_end, 0u);
  EXPECT_GE(fallen.trimmed_end, 1u);
  EXPECT_GT(local(fallen.path.back()).z(), -0.5e-3);
  EXPECT_EQ(past.first, 0u);  // the edge points begin 40 mm inside the path's start
  EXPECT_EQ(untrimmed.trimmed_end, 0u);
  EXPECT_EQ(untrimmed.path.size(), line(-0.09, 0.102).size());
  // The segments follow: the last one ends at the trimmed path's last point.
  const std::size_t points = line(-0.09, 0.102).size();
  std::vector<core::Segment> segs(2);
  segs[0].first = 0, segs[0].last = 60, segs[1].first = 60, segs[1].last = points - 1;
  const auto within = core::segments_within(segs, past);
  ASSERT_EQ(within.size(), 2u);
  EXPECT_EQ(within[0].last, 60u);
  EXPECT_EQ(within[1].last, past.path.size() - 1);
}

// A stretch of a wave (1.5 mm amplitude over 60 mm) that the hand's path made look straight,
// a straight edge and a circular one: the corner points along each (0.2 mm noise) keep the
// line and the arc, and turn the wave's "line" back into a curve.
TEST(Fusion, TheScannedEdgeConfirmsALineOrAnArc) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  core::Points path, edges;
  std::vector<core::Segment> segs(3);
  auto add = [&](core::SegmentClass kind, auto&& edge_at, auto&& path_at) {
    core::Segment s;
    s.kind = kind;
    s.first = path.empty() ? 0 : path.size();
    for (double t = 0.0; t <= 1.0 + 1e-9; t += 0.02) path.push_back(path_at(t));
    s.last = path.size() - 1;
    for (double t = 0.0; t <= 1.0 + 1e-9; t += 0.004)
      edges.push_back(edge_at(t) + Vector3d(n(rng), n(rng), n(rng)));
    return s;
  };
  auto wave = [](double t) {
    return Vector3d(0.1 * t, 1.5e-3 * std::sin(2.0 * M_PI * 0.1 * t / 0.06), 0.0);
  };
  segs[0] = add(core::SegmentClass::Straight, wave,
                [](double t) { return Vector3d(0.1 * t, 0.0, 0.0); });
  auto straight = [](double t) { return Vector3d(0.1 * t, 0.05, 0.0); };
  segs[1] = add(core::SegmentClass::Straight, straight, straight);
  auto arc = [](double t) {
    return Vector3d(0.075 * std::cos(t), 0.2 + 0.075 * std::sin(t), 0.0);
  };
  segs[2] = add(core::SegmentClass::CircularArc, arc, arc);
  const core::SurfaceReconstructParams fp;
  const auto out =
      core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m, fp.confirm_rms_m);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].kind, core::SegmentClass::Curved);
  EXPECT_EQ(out[1].kind, core::SegmentClass::Straight);
  EXPECT_EQ(out[2].kind, core::SegmentClass::CircularArc);
  // With a bound the wave's RMS (1.06 mm) passes, the wave stays a "line".
  const auto loose = core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m, 2e-3);
  EXPECT_EQ(loose[0].kind, core::SegmentClass::Straight);
}

// The wave slab's flank, 60 mm of z = 15 mm cos(2 pi (x + 10 mm) / 160 mm) (its front top edge
// from 10 mm past a crest down toward the trough): 0.52 mm RMS from its best line, a bow the
// hand's path (1-1.5 mm RMS about a line) cannot show. Its corner points (0.2 mm noise) turn
// the hand's "line" back into a curve; a straight edge whose corner points scatter 0.3 mm RMS
// (the most the Kinect's noise leaves on the twin's straight edges) stays a line. The bound
// before (0.75 mm) kept the flank a line.
TEST(Fusion, TheScanTurnsAWaveFlankTakenForALineBackIntoACurve) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.2e-3), wide(0.0, 0.3e-3 / std::sqrt(2.0));
  core::Points path, edges, straight_edges;
  for (int i = 0; i <= 40; ++i) path.emplace_back(1.5e-3 * i, 0.0, 0.0);
  for (int i = 0; i <= 240; ++i) {
    const double x = 0.25e-3 * i;
    const double z = 15e-3 * std::cos(2.0 * M_PI * (x + 0.01) / 0.16);
    // the flank with its mean slope taken out: within the band of the hand's straight path
    const double chord =
        15e-3 * std::cos(2.0 * M_PI * 0.01 / 0.16) +
        (15e-3 * std::cos(2.0 * M_PI * 0.07 / 0.16) - 15e-3 * std::cos(2.0 * M_PI * 0.01 / 0.16)) *
            x / 0.06;
    edges.emplace_back(x + n(rng), n(rng), z - chord + n(rng));
    straight_edges.emplace_back(x, wide(rng), wide(rng));
  }
  std::vector<core::Segment> segs(1);
  segs[0].kind = core::SegmentClass::Straight;
  segs[0].first = 0, segs[0].last = path.size() - 1;
  const core::SurfaceReconstructParams fp;
  const auto flank =
      core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m, fp.confirm_rms_m);
  const auto straight = core::segments_the_scan_confirms(path, segs, straight_edges,
                                                         fp.confirm_band_m, fp.confirm_rms_m);
  const auto before =
      core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m, 0.75e-3);
  std::printf("flank: corner points %.2f mm RMS from their line; straight edge: %.2f mm\n",
              flank[0].scan_rms_m * 1e3, straight[0].scan_rms_m * 1e3);
  EXPECT_EQ(flank[0].kind, core::SegmentClass::Curved);
  EXPECT_EQ(straight[0].kind, core::SegmentClass::Straight);
  EXPECT_EQ(before[0].kind, core::SegmentClass::Straight);
}

// A straight edge that ends where a second edge crosses it (the part's end face: corner
// points running 5 mm down from the end), and a hand that ran 3 mm past the end. Judged over
// the points the ends keep (the overrun left out), the line stands; over the whole path the
// crossing edge's points within the band make it look bent.
TEST(Fusion, TheScanJudgesALineOverThePointsTheEndsKeep) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  core::Points path, edges;
  for (int i = 0; i <= 68; ++i) path.emplace_back(1.5e-3 * i, 0.0, 0.0);  // to 102 mm
  for (int i = 0; i <= 400; ++i) edges.emplace_back(0.25e-3 * i + n(rng), n(rng), n(rng));
  for (int i = 1; i <= 40; ++i)
    for (int k = 0; k < 3; ++k) edges.emplace_back(0.1 + n(rng), n(rng), -0.125e-3 * i + n(rng));
  std::vector<core::Segment> segs(1);
  segs[0].kind = core::SegmentClass::Straight;
  segs[0].first = 0, segs[0].last = path.size() - 1;
  const core::SurfaceReconstructParams fp;
  const std::size_t keep_to = 67;  // the points up to 99 mm
  const auto kept = core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m,
                                                     fp.confirm_rms_m, 0, keep_to);
  const auto whole =
      core::segments_the_scan_confirms(path, segs, edges, fp.confirm_band_m, fp.confirm_rms_m);
  std::printf("over the kept points: %.2f mm RMS; over the whole path: %.2f mm\n",
              kept[0].scan_rms_m * 1e3, whole[0].scan_rms_m * 1e3);
  EXPECT_EQ(kept[0].kind, core::SegmentClass::Straight);
  EXPECT_EQ(whole[0].kind, core::SegmentClass::Curved);
}

// An edge whose corner points stop 0.5 mm short of the part's end face (x = 100 mm): a hand
// 1.2 mm past the face is within the allowance of the corner points' reach, but the scanned
// end face (points with normals along the edge, 0.2 mm noise) says where the part ends: the
// path stops at it. Without the face (or with end_face off) the allowance keeps the point.
TEST(PathEnds, APathStopsAtThePartsScannedEndFace) {
  std::mt19937_64 rng(4);
  const Eigen::Isometry3d T = random_pose(rng);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  core::Points edges, face;
  std::vector<Vector3d> normals;
  for (double x = -0.05; x <= 0.0995 + 1e-9; x += 1e-3)
    edges.push_back(T * Vector3d(x, n(rng), n(rng)));
  for (double y = -0.015; y <= 0.015 + 1e-9; y += 3e-3)
    for (double z = -0.015; z <= 0.0 + 1e-9; z += 3e-3) {
      face.push_back(T * Vector3d(0.1 + n(rng), y, z));
      normals.push_back(T.linear() * Vector3d(1.0, 0.05 * n(rng) / 0.2e-3, 0.0).normalized());
    }
  core::Points path;
  for (double x = -0.09; x <= 0.1012 + 1e-9; x += 1.5e-3) path.push_back(T * Vector3d(x, 0.2e-3, 0.0));
  path.push_back(T * Vector3d(0.1012, 0.2e-3, 0.0));
  auto local = [&](const Vector3d& x) { return T.inverse() * x; };
  const core::PathEndParams ep;
  const core::PathEnds with_face = core::trim_path_ends(path, edges, ep, {&face, &normals});
  const core::PathEnds without = core::trim_path_ends(path, edges, ep);
  core::PathEndParams off = ep;
  off.end_face = false;
  const core::PathEnds switched_off = core::trim_path_ends(path, edges, off, {&face, &normals});
  EXPECT_GE(with_face.trimmed_end, 1u);
  EXPECT_LE(local(with_face.path.back()).x(), 0.1 + 0.5e-3);
  EXPECT_EQ(without.trimmed_end, 0u);
  EXPECT_EQ(switched_off.trimmed_end, 0u);
}

// The path's first segment, straight as the hand drew it, along an edge that curls 6 mm away
// over its first 20 mm (a gentle curve's start taken for a line), then a right-angle corner
// into a straight second leg. At the path's own end the edge points count, so the first
// segment comes back curved; at the shared break point the other leg's points are left out,
// so the second leg stays straight.
TEST(Fusion, TheScanJudgesALineUpToThePathsFreeEnd) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 0.2e-3);
  core::Points path, edges;
  for (int i = 0; i <= 60; ++i) path.emplace_back(1e-3 * i, 0.0, 0.0);
  for (int i = 1; i <= 60; ++i) path.emplace_back(0.06, 1e-3 * i, 0.0);
  auto curl = [](double x) { return x < 0.02 ? 6e-3 * std::pow((0.02 - x) / 0.02, 2) : 0.0; };
  for (int i = 0; i <= 240; ++i) {
    const double x = 0.25e-3 * i;
    edges.push_back(Vector3d(x, -curl(x), 0.0) + Vector3d(n(rng), n(rng), n(rng)));
    edges.push_back(Vector3d(0.06, x, 0.0) + Vector3d(n(rng), n(rng), n(rng)));
  }
  std::vector<core::Segment> segs(2);
  segs[0].kind = segs[1].kind = core::SegmentClass::Straight;
  segs[0].first = 0, segs[0].last = 60, segs[1].first = 60, segs[1].last = 120;
  const auto out = core::segments_the_scan_confirms(path, segs, edges, 8e-3, 0.75e-3);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].kind, core::SegmentClass::Curved);
  EXPECT_EQ(out[1].kind, core::SegmentClass::Straight);
}

// A right-angle corner whose second leg's face beyond was not scanned: edge points along the
// first leg only. The coverage says how much of the path they confirm and where they stop:
// the second leg from 20 mm (the radius) past the corner on.
TEST(Registration, EdgeCoverageSaysWhereNoScannedEdgeConfirmsThePath) {
  core::Points path, edges;
  for (int i = 0; i <= 100; ++i) path.emplace_back(1e-3 * i, 0.0, 0.0);
  for (int i = 1; i <= 100; ++i) path.emplace_back(0.1, 1e-3 * i, 0.0);
  for (int i = 0; i <= 400; ++i) edges.emplace_back(0.25e-3 * i, 0.3e-3, -0.2e-3);
  const core::EdgeCoverage c = core::edge_coverage(path, edges, 20e-3);
  // Second-leg points within 20 mm of the edge's end (0.1, 0.0003): y < 19.7 mm.
  EXPECT_NEAR(c.gap_from_m, 0.120, 1.01e-3);
  EXPECT_NEAR(c.gap_to_m, 0.200, 1e-9);
  EXPECT_NEAR(c.share, 120.0 / 201.0, 1.5 / 201.0);
  ASSERT_EQ(c.gaps.size(), 1u);
  EXPECT_DOUBLE_EQ(c.gaps[0].first, c.gap_from_m);
  EXPECT_DOUBLE_EQ(c.gaps[0].second, c.gap_to_m);
  // Two stretches unseen (the edge missing 40-70 mm along the first leg too): both listed, in
  // order along the path; the longest is the one the report names.
  core::Points holed;
  for (const auto& e : edges)
    if (e.x() < 0.040 - 20e-3 || e.x() > 0.070 + 20e-3) holed.push_back(e);
  const core::EdgeCoverage two = core::edge_coverage(path, holed, 20e-3);
  ASSERT_EQ(two.gaps.size(), 2u);
  EXPECT_NEAR(two.gaps[0].first, 0.040, 1.01e-3);
  EXPECT_NEAR(two.gaps[0].second, 0.070, 1.01e-3);
  EXPECT_NEAR(two.gap_from_m, 0.120, 1.01e-3);
  // Both legs scanned: everything confirmed, no gap.
  for (int i = 1; i <= 400; ++i) edges.emplace_back(0.1 + 0.3e-3, 0.25e-3 * i, -0.2e-3);
  const core::EdgeCoverage all = core::edge_coverage(path, edges, 20e-3);
  EXPECT_DOUBLE_EQ(all.share, 1.0);
  EXPECT_DOUBLE_EQ(all.gap_to_m - all.gap_from_m, 0.0);
  EXPECT_TRUE(all.gaps.empty());
  EXPECT_DOUBLE_EQ(core::edge_coverage(path, {}, 20e-3).share, 0.0);
}
