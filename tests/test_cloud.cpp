// Cloud processing and target frames (thesis §5.5, Alg. 6.4.1, §6.6) on a synthetic scan of a
// 250 x 120 x 80 mm box with Kinect-like noise and outliers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <tuple>

#include "box_scan.hpp"
#include "tracetwin/core/cloud.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/target_frames.hpp"

using namespace tracetwin;
using Eigen::Vector3d;

namespace {
const Vector3d kHalf = tracetwin::testing::kBoxHalf;
const Vector3d kScanner(0.3, -0.4, 0.6);

// Points on the box faces the scanner sees, σ 1 mm along the line of sight, 1 % outliers.
core::Points scan_box(std::mt19937_64& rng) {
  return tracetwin::testing::box_scan(kScanner, 1e-3, 0.01, rng);
}

// Distance from p to the nearest of the box's 12 edges.
double edge_distance(const Vector3d& p) {
  double best = 1e9;
  const double X[2] = {-kHalf.x(), kHalf.x()}, Y[2] = {-kHalf.y(), kHalf.y()}, Z[2] = {0.0, 0.08};
  for (double a : Y)
    for (double b : Z)
      best = std::min(
          best, std::hypot(p.y() - a, p.z() - b) + std::max(0.0, std::abs(p.x()) - kHalf.x()));
  for (double a : X)
    for (double b : Z)
      best = std::min(
          best, std::hypot(p.x() - a, p.z() - b) + std::max(0.0, std::abs(p.y()) - kHalf.y()));
  for (double a : X)
    for (double b : Y)
      best = std::min(
          best, std::hypot(p.x() - a, p.y() - b) + std::max(0.0, std::abs(p.z() - 0.04) - 0.04));
  return best;
}

core::Points top_front_edge() {
  core::Points p;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1.5e-3) p.emplace_back(x, -kHalf.y(), 0.08);
  return p;
}
}  // namespace

TEST(Cloud, NormalsOnANoisyFaceAndEdgesOfABox) {
  std::mt19937_64 rng(1);
  const core::Points scan = scan_box(rng);
  const core::Points path = top_front_edge();
  const core::CloudParams cp;  // the defaults
  const core::SurfaceCloud c = core::process_cloud(scan, kScanner, path, cp);
  std::cout << "cloud: " << c.input << " scanned, " << c.cropped << " near the path, "
            << c.after_radius << " after radius, " << c.after_statistical
            << " after statistical outlier removal, " << c.points.size() << " smoothed\n";
  EXPECT_LT(c.cropped, c.input);
  EXPECT_LT(c.after_statistical, c.cropped);
  // Normals on the top face, away from its edges and from the crop's border (where the MLS
  // neighbourhood is one-sided): a wider crop for this part.
  core::CloudParams wide = cp;
  wide.crop_radius_m = 0.06;
  const core::SurfaceCloud cw = core::process_cloud(scan, kScanner, path, wide);
  std::vector<double> ang;
  for (std::size_t i = 0; i < cw.points.size(); ++i) {
    const Vector3d& p = cw.points[i];
    const double from_path = std::hypot(p.y() + kHalf.y(), p.z() - 0.08);
    if (std::abs(p.z() - 0.08) > 3e-3 || edge_distance(p) < 12e-3 ||
        from_path > wide.crop_radius_m - wide.mls_radius_m || std::abs(p.x()) > 0.1)
      continue;
    ang.push_back(std::acos(std::min(1.0, cw.normals[i].dot(Vector3d::UnitZ()))) * 180.0 / M_PI);
  }
  ASSERT_GT(ang.size(), 100u);
  std::sort(ang.begin(), ang.end());
  const double p95 = ang[ang.size() * 95 / 100];
  std::cout << "top-face normals: median " << ang[ang.size() / 2] << "°, 95 % within " << p95
            << "° (" << ang.size() << " points)\n";
  EXPECT_LT(p95, 2.0);
  // Edge points: the top 15 % by curvature, nearly all on a true edge.
  const core::Points e = c.edge_points();
  std::size_t near = 0;
  for (const auto& p : e) near += edge_distance(p) <= 3e-3 ? 1 : 0;
  std::cout << "edge points: " << e.size() << ", " << 100.0 * near / e.size()
            << " % within 3 mm of a true edge\n";
  EXPECT_GT(e.size(), 50u);
  EXPECT_GE(static_cast<double>(near), 0.9 * static_cast<double>(e.size()));
  // Moved onto the corner (the two faces' planes meet there), they lie on the edges.
  const core::Points corners = core::corner_points(c, 8e-3);
  std::vector<double> cd;
  for (const auto& p : corners) cd.push_back(edge_distance(p));
  std::sort(cd.begin(), cd.end());
  std::vector<double> raw;
  for (const auto& p : e) raw.push_back(edge_distance(p));
  std::sort(raw.begin(), raw.end());
  std::cout << "edge points to the true edge, median: raw " << raw[raw.size() / 2] * 1e3
            << " mm, on the corner " << cd[cd.size() / 2] * 1e3 << " mm\n";
  EXPECT_LT(cd[cd.size() / 2], 0.5 * raw[raw.size() / 2]);
  EXPECT_LT(cd[cd.size() / 2], 1e-3);
}

TEST(TargetFrames, ContactFramesAlongABoxEdge) {
  std::mt19937_64 rng(2);
  const core::Points scan = scan_box(rng);
  const core::Points path = top_front_edge();
  const core::SurfaceCloud c = core::process_cloud(scan, kScanner, path, core::CloudParams{});
  const Vector3d towards_scanner = (kScanner - Vector3d(0, -0.06, 0.08)).normalized();
  const auto normals = core::path_normals(path, c, 20e-3, towards_scanner);
  const auto frames = core::contact_frames(path, normals);
  ASSERT_EQ(frames.size(), path.size());
  double worst = 0.0;
  for (const auto& T : frames) {
    const Eigen::Matrix3d R = T.linear();
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
    EXPECT_GT(R.col(0).dot(Vector3d::UnitX()), 0.999) << "x along the path direction";
    const double errd = std::acos(std::min(1.0, -R.col(2).dot(Vector3d::UnitZ()))) * 180 / M_PI;
    worst = std::max(worst, errd);
  }
  std::cout << "contact frames: worst normal error " << worst << "°\n";
  EXPECT_LT(worst, 2.0);
  // Flipped direction for reach; non-contact frames turn x toward the robot side.
  const auto flipped = core::contact_frames(path, normals, true);
  EXPECT_LT(flipped[5].linear().col(0).dot(Vector3d::UnitX()), -0.999);
  const auto nc = core::non_contact_frames(path, normals, Vector3d(-0.6, 0, 0));
  EXPECT_NEAR(nc[0].linear().col(2).dot(-normals[0]), 1.0, 1e-12);
  EXPECT_NEAR(nc[0].linear().determinant(), 1.0, 1e-9);
}

// A top curved along the path, z = 15 sin(2πx / 160) mm (the wave slab's): its normal turns
// 2.7°/mm at most. Exact normals, no noise: what is left is the methods' own error.
TEST(TargetFrames, NormalsOnAFaceCurvedAlongThePath) {
  core::SurfaceCloud c;
  const double A = 0.015, k = 2.0 * M_PI / 0.16;
  auto normal = [&](double x) { return Vector3d(-A * k * std::cos(k * x), 0, 1).normalized(); };
  for (double x = -0.12; x <= 0.12 + 1e-9; x += 1e-3)
    for (double y = 0.0; y <= 0.025 + 1e-9; y += 1e-3) {  // the face beyond y = 0, the edge
      c.points.emplace_back(x, y, A * std::sin(k * x));
      c.normals.push_back(normal(x));
      c.curvature.push_back(0.0);
      c.edge.push_back(0);
    }
  core::Points path;
  for (double x = -0.1; x <= 0.1 + 1e-9; x += 1.5e-3) path.emplace_back(x, 0.0, A * std::sin(k * x));
  auto worst = [&](const std::vector<Vector3d>& n) {
    double w = 0.0;
    for (std::size_t i = 0; i < path.size(); ++i)
      w = std::max(w, std::acos(std::min(1.0, n[i].dot(normal(path[i].x())))) * 180.0 / M_PI);
    return w;
  };
  const Vector3d up = Vector3d::UnitZ();
  const double sphere = worst(core::path_normals(path, c, 20e-3, up));
  const double slab = worst(core::path_normals(path, c, 20e-3, up, 3e-3));
  std::printf("normals on a wavy top: worst %.2f° (sphere), %.2f° (3 mm slab)\n", sphere, slab);
  EXPECT_GT(sphere, 3.0);  // the tight cluster is wherever most normals agree
  EXPECT_LT(slab, 1.0);
  // Smoothed over ± h = 15 mm: the fit along the path keeps the ends unbiased (a one-sided mean
  // is θ'·h/2 off, up to 7° at these ends; 8° on freeform_edge); what is left is the window's
  // second-order bias, θ''·h²/6 ≤ A k³ h²/6 = 1.95°.
  std::vector<Vector3d> exact;
  for (const auto& p : path) exact.push_back(normal(p.x()));
  const double smoothed = worst(core::smooth_normals(path, exact, 15e-3));
  std::printf("smoothed exact normals: worst %.2f°\n", smoothed);
  EXPECT_LT(smoothed, 1.95);
}

// The wave slab's top turns 27° over 40 mm at its crests: within corner_points' 20 mm the top
// splits into several 10° clusters of normals, and the two largest were both of it (parallel:
// no corner). The second face is sought beyond 30° of the first: the front face.
TEST(CloudProcessing, ACornerUnderACurvedFaceIsFound) {
  core::SurfaceCloud c;
  const double A = 0.015, k = 2.0 * M_PI / 0.16;
  auto top = [&](double x) { return A * std::sin(k * x); };
  auto add = [&](const Vector3d& p, const Vector3d& n, bool edge) {
    c.points.push_back(p);
    c.normals.push_back(n.normalized());
    c.curvature.push_back(edge ? 0.1 : 0.0);
    c.edge.push_back(edge ? 1 : 0);
  };
  for (double x = -0.0; x <= 0.08 + 1e-9; x += 1e-3) {
    const Vector3d nt(-A * k * std::cos(k * x), 0, 1);
    for (double y = 1e-3; y <= 0.025 + 1e-9; y += 1e-3) add(Vector3d(x, y, top(x)), nt, false);
    if (std::lround(x * 1e3) % 3 == 0)  // the front face seen at a slant: sampled sparser
      for (double z = 1e-3; z <= 0.025 + 1e-9; z += 3e-3)
        add(Vector3d(x, 0, top(x) - z), Vector3d(0, -1, 0), false);
    add(Vector3d(x, 0, top(x)), Vector3d(0, -1, 1), true);
  }
  // Around the crest at x = 40 mm, the face's normal turning fastest.
  int found = 0, edges = 0;
  double worst = 0.0;
  for (const auto& p : core::corner_points(c, 20e-3, 12e-3, 0.1e-3, false)) {
    if (std::abs(p.x() - 0.04) > 0.01) continue;
    ++found;
    worst = std::max(worst, std::hypot(p.y(), p.z() - top(p.x())));
  }
  for (std::size_t i = 0; i < c.points.size(); ++i)
    edges += c.edge[i] && std::abs(c.points[i].x() - 0.04) <= 0.01;
  std::printf("under a curved top: %d corner points of %d edge points, worst %.3f mm\n", found,
              edges, worst * 1e3);
  EXPECT_GE(found, edges);  // every edge point has its corner (one may move in across the end)
  EXPECT_LT(worst, 0.3e-3);
}

TEST(Cloud, BadInputIsAClearError) {
  std::mt19937_64 rng(3);
  const core::Points scan = scan_box(rng);
  core::Points far_path = {Vector3d(2, 2, 2), Vector3d(2.1, 2, 2)};
  try {
    core::process_cloud(scan, kScanner, far_path, core::CloudParams{});
    FAIL();
  } catch (const core::StageError& e) {
    EXPECT_EQ(e.stage(), "cloud");
    EXPECT_NE(std::string(e.what()).find("no scan point lies within"), std::string::npos);
  }
  EXPECT_THROW(core::process_cloud({}, kScanner, top_front_edge(), {}), core::StageError);
  // A degenerate path: two coincident points cannot give a direction.
  const core::Points dup = {Vector3d(0, 0, 0), Vector3d(0, 0, 0)};
  EXPECT_THROW(core::contact_frames(dup, {Vector3d::UnitZ(), Vector3d::UnitZ()}), core::StageError);
  // A normal along the path direction cannot give a frame.
  const core::Points line = {Vector3d(0, 0, 0), Vector3d(0.01, 0, 0)};
  EXPECT_THROW(core::contact_frames(line, {Vector3d::UnitX(), Vector3d::UnitX()}),
               core::StageError);
}

TEST(CloudProcessing, CornerPointsRefitAwayFromTheMlsRoundingLoseTheirBias) {
  // Noise-free faces: MLS (10 mm) still rounds the corner, and face planes fitted across the
  // rounded band put the corner off the true edge; refitted without the points within 10 mm
  // of the first edge line, the planes meet on it.
  std::mt19937_64 rng(5);
  const core::Points scan = tracetwin::testing::box_scan(kScanner, 0.0, 0.0, rng);
  const core::SurfaceCloud c =
      core::process_cloud(scan, kScanner, top_front_edge(), core::CloudParams{});
  auto mean_offset = [&](double exclude) {
    double sum = 0.0;
    int n = 0;
    for (const auto& p : core::corner_points(c, 20e-3, exclude)) {
      if (std::abs(p.x()) > 0.09 || edge_distance(p) > 5e-3) continue;
      sum += edge_distance(p);
      ++n;
    }
    return n > 0 ? sum / n : 1.0;
  };
  const double plain = mean_offset(0.0), refit = mean_offset(10e-3);
  std::cout << "corner points to the true edge, mean: " << plain * 1e3 << " mm, refitted "
            << refit * 1e3 << " mm\n";
  EXPECT_LT(refit, 0.5 * plain);
  EXPECT_LT(refit, 0.3e-3);
}

TEST(CloudProcessing, EdgePointsWithOneFaceAroundThemAreLeftOutUnlessAsked) {
  // The front face never scanned (a side view out of reach): along the top front edge only the
  // top is there, and its border is no corner.
  std::mt19937_64 rng(5);
  core::Points scan;
  for (const auto& p : tracetwin::testing::box_scan(kScanner, 0.3e-3, 0.0, rng))
    if (!(p.y() < -kHalf.y() + 1e-3 && p.z() < 0.08 - 1e-3)) scan.push_back(p);
  const core::SurfaceCloud c =
      core::process_cloud(scan, kScanner, top_front_edge(), core::CloudParams{});
  auto near_front = [&](bool keep) {
    int n = 0;
    for (const auto& p : core::corner_points(c, 20e-3, 12e-3, 0.1e-3, keep))
      n += std::abs(p.x()) < 0.09 && std::abs(p.y() + kHalf.y()) < 8e-3 &&
           std::abs(p.z() - 0.08) < 8e-3;
    return n;
  };
  const int kept = near_front(true), left_out = near_front(false);
  std::cout << "edge points along the unscanned front: " << kept << " kept as they are, "
            << left_out << " when left out\n";
  EXPECT_GT(kept, 50);
  EXPECT_EQ(left_out, 0);
}

TEST(CloudProcessing, ASparselySampledFaceSurvivesTheLocalOutlierRemoval) {
  // The front face seen at a slant: a quarter of the top's sampling density. The global
  // statistical test takes its points' longer neighbour distances for outliers; the local one
  // compares them with their neighbours'. Either way the scattered outliers go.
  std::mt19937_64 rng(3);
  core::Points scan;
  int front = 0;
  for (const auto& p : tracetwin::testing::box_scan(kScanner, 0.3e-3, 0.01, rng)) {
    const bool on_front = std::abs(p.y() + kHalf.y()) < 1.5e-3 && p.z() < 0.078 &&
                          std::abs(p.x()) <= kHalf.x() + 1e-3;
    if (on_front && front++ % 4 != 0) continue;
    scan.push_back(p);
  }
  auto count = [&](bool local, int& on_front, int& off_faces) {
    core::CloudParams cp;
    cp.sor_local = local;
    const core::SurfaceCloud c = core::process_cloud(scan, kScanner, top_front_edge(), cp);
    on_front = off_faces = 0;
    for (const auto& p : c.points) {
      on_front += std::abs(p.y() + kHalf.y()) < 1.5e-3 && p.z() < 0.07;
      const double off = std::min({std::abs(p.z() - 0.08), std::abs(p.y() + kHalf.y()),
                                   std::abs(p.x() - kHalf.x())});
      off_faces += off > 3e-3;
    }
    return c.after_statistical;
  };
  int local_front = 0, local_off = 0, global_front = 0, global_off = 0;
  const std::size_t kept_local = count(true, local_front, local_off);
  const std::size_t kept_global = count(false, global_front, global_off);
  std::cout << "front-face points kept: local " << local_front << ", global " << global_front
            << "; points > 3 mm off every face: local " << local_off << ", global " << global_off
            << " (" << kept_local << " / " << kept_global << " after the outlier removal)\n";
  EXPECT_GT(local_front, 200);
  EXPECT_LT(2 * global_front, local_front);
  EXPECT_LE(local_off, 2);
}

// The point budget: a cloud that keeps more than max_points after the voxel filter is thinned
// again with the voxel grown by √(points / max_points), so the same faces are kept, sampled
// coarser; within the budget nothing changes.
TEST(CloudProcessing, ACloudOverItsPointBudgetIsSampledCoarser) {
  std::mt19937_64 rng(3);
  // Four views' worth of points (overlapping views, as a corner's scans are), 2 mm voxels:
  // the voxel is coarser than the merged points' spacing.
  core::Points scan;
  for (int k = 0; k < 4; ++k) {
    const core::Points one = scan_box(rng);
    scan.insert(scan.end(), one.begin(), one.end());
  }
  core::CloudParams cp;
  cp.voxel_m = 2e-3;
  cp.max_points = 0;
  const core::SurfaceCloud free = core::process_cloud(scan, kScanner, top_front_edge(), cp);
  EXPECT_DOUBLE_EQ(free.voxel_m, 2e-3);
  cp.max_points = static_cast<int>(free.after_radius / 2);
  const core::SurfaceCloud bound = core::process_cloud(scan, kScanner, top_front_edge(), cp);
  std::printf("%zu points at 2 mm; a budget of %d: %zu at %.2f mm\n", free.after_radius,
              cp.max_points, bound.after_radius, bound.voxel_m * 1e3);
  EXPECT_GT(bound.voxel_m, 2.6e-3);
  EXPECT_LE(bound.after_radius, static_cast<std::size_t>(1.1 * cp.max_points));
  EXPECT_GE(bound.after_radius, static_cast<std::size_t>(0.8 * cp.max_points));
  // Both faces beside the edge are still there: normals up (the top) and along -y (the front).
  int up = 0, front = 0;
  for (const auto& n : bound.normals) up += n.z() > 0.9, front += n.y() < -0.9;
  EXPECT_GT(up, 100);
  EXPECT_GT(front, 100);
  cp.max_points = static_cast<int>(2 * free.after_radius);
  EXPECT_DOUBLE_EQ(core::process_cloud(scan, kScanner, top_front_edge(), cp).voxel_m, 2e-3);
}

// A view added for a stretch whose front face the first views missed: the cloud processed
// again there finds the stretch's corner points, keeps the rest as it was, and with no new
// point gives back the cloud it started from (every stage's neighbourhood within reach, the
// voxels aligned to the axes, the first cloud's outlier bound and edge curvature).
TEST(CloudProcessing, AnUpdateNearAnAddedViewChangesTheCloudOnlyThere) {
  std::mt19937_64 rng(4);
  const core::Points all = scan_box(rng);
  auto in_stretch = [](const Vector3d& p) { return p.x() >= 0.0 && p.x() <= 0.04; };
  core::Points first;  // the front face unseen along the stretch
  for (const auto& p : all)
    if (!(in_stretch(p) && p.y() < -kHalf.y() + 5e-3 && p.z() < 0.08 - 2e-3)) first.push_back(p);
  core::CloudParams cp;
  cp.voxel_m = 1e-3;
  const core::Points path = top_front_edge();
  const core::SurfaceCloud before = core::process_cloud(first, kScanner, path, cp);
  core::Points region;
  for (const auto& p : path)
    if (in_stretch(p)) region.push_back(p);
  const std::vector<Eigen::AlignedBox3d> inner = core::crop_boxes({region}, cp.crop_radius_m);
  auto sorted = [](core::Points p) {
    std::sort(p.begin(), p.end(), [](const Vector3d& a, const Vector3d& b) {
      return std::tie(a.x(), a.y(), a.z()) < std::tie(b.x(), b.y(), b.z());
    });
    return p;
  };
  // No new point: the same cloud.
  const core::SurfaceCloud same = core::update_cloud(before, first, kScanner, path, {region}, cp);
  const core::Points a = sorted(before.points), b = sorted(same.points);
  ASSERT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  EXPECT_LT(worst, 1e-9);
  // The added view's points: outside the region the points as they were, in their order.
  const core::SurfaceCloud updated = core::update_cloud(before, all, kScanner, path, {region}, cp);
  core::Points kept, outside;
  std::size_t again = 0;
  for (const auto& p : before.points)
    if (!core::within_any(inner, p)) kept.push_back(p);
  for (const auto& p : updated.points)
    core::within_any(inner, p) ? void(++again) : outside.push_back(p);
  ASSERT_EQ(outside.size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(outside[i], kept[i]);
  auto corners_in_stretch = [&](const core::SurfaceCloud& c) {
    int n = 0;
    for (const auto& p : core::corner_points(c, cp.corner_radius_m, cp.corner_exclude_m,
                                             cp.corner_sagitta_m, false))
      n += p.x() > 0.005 && p.x() < 0.035 && edge_distance(p) < 1e-3;
    return n;
  };
  const int before_n = corners_in_stretch(before), after_n = corners_in_stretch(updated);
  std::printf(
      "update: %zu of %zu points processed again; corner points on the stretch: %d "
      "before, %d after\n",
      again, updated.points.size(), before_n, after_n);
  EXPECT_EQ(before_n, 0);
  EXPECT_GT(after_n, 20);
  EXPECT_LT(again, updated.points.size() * 3 / 4);
}
