// Resampling, segmentation, classification, fits and path-only reconstruction
// (thesis §6.2, §6.3, §6.5; paper §III with α = 1), against analytic curves.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "path_curves.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/params.hpp"
#include "tracetwin/core/path.hpp"

using namespace tracetwin;
using namespace tracetwin::testing;

TEST(TipPath, AppliesTheOffsetAndKeepsGaps) {
  std::vector<hal::RigidBodySample> pen(3);
  for (int k = 0; k < 3; ++k) {
    pen[k].time_s = k * 0.01;
    pen[k].valid = k != 1;
    pen[k].pose =
        Eigen::Translation3d(k, 0, 0) * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ());
  }
  const auto tip = core::tip_path(pen, Eigen::Vector3d(0, 0, -0.15));
  ASSERT_EQ(tip.size(), 3u);
  EXPECT_FALSE(tip[1].valid);
  EXPECT_TRUE((tip[2].position - Eigen::Vector3d(2, 0, -0.15)).norm() < 1e-12);
  const auto tip2 = core::tip_path(pen, Eigen::Vector3d(0.1, 0, 0));
  EXPECT_TRUE((tip2[0].position - Eigen::Vector3d(0, 0.1, 0)).norm() < 1e-12);
}

TEST(TipPath, APoseThatFitsItsMarkersBadlyIsAGap) {
  // A take at 120 Hz with ~0.1 mm marker fits; one frame took a reflection for a marker: its
  // pose sits 9 mm off and fits four times worse. It must not reach the filter as a sample.
  std::vector<hal::RigidBodySample> pen(40);
  for (int k = 0; k < 40; ++k) {
    pen[k].time_s = k / 120.0;
    pen[k].valid = true;
    pen[k].pose = Eigen::Translation3d(0.04 * k / 120.0, 0, 0);
    pen[k].mean_marker_error_m = (0.09 + 0.002 * (k % 5)) * 1e-3;
  }
  pen[20].pose.translation() += Eigen::Vector3d(0, 9e-3, 0);
  pen[20].mean_marker_error_m = 0.4e-3;
  const auto tip = core::tip_path(pen, Eigen::Vector3d(0, 0, -0.15));
  ASSERT_EQ(tip.size(), 40u);
  EXPECT_FALSE(tip[20].valid);
  for (int k = 0; k < 40; ++k)
    if (k != 20) {
      EXPECT_TRUE(tip[k].valid) << k;
    }
}

TEST(Resample, SpacingWithinOnePercent) {
  std::mt19937_64 rng(1);
  // A hand-like recording: 120 Hz along a curve at a varying speed, with noise.
  Points raw;
  for (int k = 0; k < 2400; ++k) {
    const double t = k / 120.0, s = 0.04 * t + 0.01 * std::sin(2 * t);
    raw.emplace_back(s, 0.03 * std::sin(s / 0.05), 0.0);
  }
  raw = add_hand_noise(raw, 0.3e-3, 0.02e-3, rng);
  const Points rs = core::resample(raw, 1.5e-3);
  ASSERT_GT(rs.size(), 100u);
  double worst = 0.0;
  for (std::size_t i = 1; i + 1 < rs.size(); ++i) {
    worst = std::max(worst, std::abs((rs[i] - rs[i - 1]).norm() - 1.5e-3) / 1.5e-3);
  }
  const double last = (rs.back() - rs[rs.size() - 2]).norm();
  EXPECT_LT(worst, 0.01);
  EXPECT_GE(last, 0.25 * 1.5e-3);
  EXPECT_LE(last, 1.25 * 1.5e-3);
  EXPECT_EQ(rs.front(), raw.front());
  EXPECT_EQ(rs.back(), raw.back());
  EXPECT_THROW(core::resample({}, 1e-3), core::StageError);
  EXPECT_THROW(core::resample(raw, 0.0), core::StageError);
}

namespace {
// An L-shaped path turning by `turn_deg` at its corner (0.1, 0, 0), 100 mm legs.
Points corner_path(double turn_deg, const Eigen::Isometry3d& T, std::mt19937_64& rng) {
  const double a = turn_deg * M_PI / 180.0;
  const Eigen::Vector3d c(0.1, 0, 0), d2(std::cos(a), std::sin(a), 0);
  Points p;
  for (int i = 0; i <= 500; ++i) p.push_back(T * Eigen::Vector3d(0.1 * i / 500.0, 0, 0));
  for (int i = 1; i <= 500; ++i) p.push_back(T * (c + 0.1 * i / 500.0 * d2));
  return core::resample(add_hand_noise(p, 0.3e-3, 0.02e-3, rng), 1.5e-3);
}
}  // namespace

TEST(Segmentation, CornersBreakWithinTwoMillimetres) {
  std::mt19937_64 rng(2);
  core::SegmentParams sp;
  core::ClassifyParams cp;
  for (double turn : {90.0, 30.0}) {
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Isometry3d T = random_pose(rng);
      const Points p = corner_path(turn, T, rng);
      const auto segs = core::segment_and_classify(p, sp, cp);
      ASSERT_EQ(segs.size(), 2u) << turn << "° corner, trial " << trial;
      const double off = (p[segs[0].last] - T * Eigen::Vector3d(0.1, 0, 0)).norm();
      EXPECT_LT(off, 2e-3) << turn << "° corner, trial " << trial;
      EXPECT_EQ(segs[0].kind, core::SegmentClass::Straight);
      EXPECT_EQ(segs[1].kind, core::SegmentClass::Straight);
    }
  }
}

TEST(Segmentation, PcaMethodFindsARightAngle) {
  std::mt19937_64 rng(3);
  core::SegmentParams sp;
  sp.method = core::SegmentParams::Method::Pca;
  const Eigen::Isometry3d T = random_pose(rng);
  const Points p = corner_path(90.0, T, rng);
  const auto breaks = core::find_breaks(p, sp);
  ASSERT_EQ(breaks.size(), 1u);
  EXPECT_LT((p[breaks[0]] - T * Eigen::Vector3d(0.1, 0, 0)).norm(), 2e-3);
}

TEST(Segmentation, SmoothArcsGiveOneSegment) {
  std::mt19937_64 rng(4);
  core::SegmentParams sp;
  for (double diameter : {0.05, 0.15, 0.3}) {
    const Points p =
        core::resample(add_hand_noise(arc(diameter / 2, 270.0 * M_PI / 180.0, random_pose(rng)),
                                      0.5e-3, 0.05e-3, rng),
                       1.5e-3);
    EXPECT_TRUE(core::find_breaks(p, sp).empty()) << "Ø" << diameter * 1e3 << " mm";
  }
}

namespace {
enum class Kind { Line, Arc, FreeForm };

// One random test curve: lines 50–300 mm; arcs Ø50–300 mm over 30–270°; free-form curves:
// full-period sine S-curves (wavelength 100–200 mm, smallest bend radius 40–80 mm) and
// spirals whose radius grows by 100–200 % over 180–270°.
Points random_curve(Kind kind, int index, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0, 1);
  const Eigen::Isometry3d T = random_pose(rng);
  if (kind == Kind::Line) return line(0.05 + 0.25 * U(rng), T);
  if (kind == Kind::Arc) return arc(0.025 + 0.125 * U(rng), (30 + 240 * U(rng)) * M_PI / 180, T);
  if (index % 2 == 0) {
    const double lam = 0.1 + 0.1 * U(rng), rmin = 0.04 + 0.04 * U(rng);
    const double A = lam * lam / (4 * M_PI * M_PI * rmin), L = lam * (1.0 + 0.5 * U(rng));
    return sample_curve(
        [=](double s) { return Eigen::Vector3d(s * L, A * std::sin(2 * M_PI * s * L / lam), 0); },
        1.3 * L, T);
  }
  const double r0 = 0.04 + 0.04 * U(rng), g = 1.0 + 1.0 * U(rng),
               th = (180 + 90 * U(rng)) * M_PI / 180;
  return sample_curve(
      [=](double s) {
        const double t = s * th, r = r0 * (1 + g * t / th);
        return Eigen::Vector3d(r * std::cos(t), r * std::sin(t), 0);
      },
      r0 * (1 + g / 2) * th, T);
}

// Fraction of 300 noisy curves (100 of each kind) that come out as one segment of their kind.
double classification_rate(double sigma, const core::ClassifyParams& cp, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  core::SegmentParams sp;
  int correct = 0;
  for (int k = 0; k < 300; ++k) {
    const Kind kind = static_cast<Kind>(k % 3);
    const Points p =
        core::resample(add_hand_noise(random_curve(kind, k / 3, rng), sigma, 0.05e-3, rng), 1.5e-3);
    const auto segs = core::segment_and_classify(p, sp, cp);
    const core::SegmentClass want = kind == Kind::Line  ? core::SegmentClass::Straight
                                    : kind == Kind::Arc ? core::SegmentClass::CircularArc
                                                        : core::SegmentClass::Curved;
    if (segs.size() == 1 && segs[0].kind == want) ++correct;
  }
  return correct / 300.0;
}
}  // namespace

TEST(Classification, AtLeast99PercentAtTheThesisNoiseLevel) {
  // Thesis §8.1: a hand-indicated edge has σ 0.5–1 mm; 0.5 mm here, with the defaults.
  for (std::uint64_t seed : {11u, 22u, 33u}) {
    const double rate = classification_rate(0.5e-3, core::ClassifyParams{}, seed);
    std::cout << "seed " << seed << ": " << rate * 100 << " % correct at σ 0.5 mm\n";
    EXPECT_GE(rate, 0.99);
  }
}

TEST(Classification, NoisierHandNeedsLooserThresholds) {
  // At σ 1 mm the defaults (1.5 mm) call too many arcs curved; thresholds at 2.5 mm recover
  // most, at the price of some free-form curves taken for arcs. Recorded, and bounded.
  core::ClassifyParams loose;
  loose.line_fit_max_m = 2.5e-3;
  loose.circle_rms_max_m = 2.5e-3;
  loose.circle_rms_ratio = 0.05;
  const double rate_default = classification_rate(1.0e-3, core::ClassifyParams{}, 11);
  const double rate_loose = classification_rate(1.0e-3, loose, 11);
  std::cout << "σ 1 mm: " << rate_default * 100 << " % with defaults, " << rate_loose * 100
            << " % with 2.5 mm thresholds\n";
  EXPECT_GE(rate_loose, 0.9);
  EXPECT_GT(rate_loose, rate_default);
}

TEST(Fits, ExactOnExactData) {
  std::mt19937_64 rng(5);
  const Eigen::Isometry3d T = random_pose(rng);
  const Points l = line(0.2, T);
  const core::LineFit lf = core::fit_line(l);
  EXPECT_LT(lf.rms_m, 1e-12);
  EXPECT_NEAR(std::abs(lf.direction.dot(T.linear().col(0))), 1.0, 1e-12);
  const Points c = arc(0.075, M_PI / 3, T);
  const core::CircleFit cf = core::fit_circle(c);
  EXPECT_NEAR(cf.radius_m, 0.075, 1e-10);
  EXPECT_LT((cf.center - T.translation()).norm(), 1e-10);
  EXPECT_LT(cf.rms_m, 1e-10);
  EXPECT_NEAR(std::abs(cf.normal.dot(T.linear().col(2))), 1.0, 1e-10);
  EXPECT_THROW(core::fit_circle(l), std::invalid_argument);
}

TEST(Fits, TaubinRadiusWithinTwoTenthsOfAMillimetre) {
  // A 90° arc of Ø150 mm (the thesis's circular edge), 0.5 mm spacing (235 points), 1 mm
  // white noise per axis. On a 90° arc centre and radius trade off: one fit's radius error has
  // a standard deviation of about 9 σ/√N (0.7 mm here, measured), which no estimator can beat
  // by much. What the fit must get right is the radius itself: its error averaged over 200
  // arcs (Taubin's fit is nearly unbiased) is within 0.2 mm, and the spread stays at the
  // statistical level.
  std::mt19937_64 rng(6);
  std::normal_distribution<double> n(0.0, 1.0);
  const int trials = 200;
  double sum = 0.0, sum2 = 0.0;
  std::size_t points = 0;
  for (int trial = 0; trial < trials; ++trial) {
    Points p = core::resample(arc(0.075, M_PI / 2, random_pose(rng)), 0.5e-3);
    for (auto& x : p) x += 1e-3 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const double e = core::fit_circle(p).radius_m - 0.075;
    sum += e;
    sum2 += e * e;
    points = p.size();
  }
  const double bias = sum / trials, sd = std::sqrt(sum2 / trials - bias * bias);
  const double expected_sd = 9.0 * 1e-3 / std::sqrt(static_cast<double>(points));
  std::cout << "radius error over " << trials << " arcs of " << points << " points: mean "
            << bias * 1e3 << " mm, sd " << sd * 1e3 << " mm (9σ/√N = " << expected_sd * 1e3
            << " mm)\n";
  EXPECT_LT(std::abs(bias), 0.2e-3);
  EXPECT_LT(sd, 1.3 * expected_sd);
}

TEST(Reconstruction, PathOnlyReducesTheErrorOnANoisyArc) {
  std::mt19937_64 rng(7);
  // Hand shake (0.5 mm RMS, wavelengths 10–40 mm) on top of the slow error (0.5 mm RMS,
  // 40–200 mm): the local polynomial removes the shake; the slow error it cannot see.
  core::ReconstructParams rp;
  rp.circles = false;  // the polynomial reconstruction, not the circle
  double e_before = 0.0, e_after = 0.0;
  for (int trial = 0; trial < 10; ++trial) {
    const Points truth = arc(0.075, M_PI, random_pose(rng));
    const Points noisy =
        add_hand_noise(add_hand_noise(truth, 0.5e-3, 0.1e-3, rng), 0.5e-3, 0.0, rng, 10e-3, 40e-3);
    const Points p = core::resample(noisy, 1.5e-3);
    std::vector<core::Segment> segs(1);
    segs[0].first = 0;
    segs[0].last = p.size() - 1;
    segs[0].kind = core::SegmentClass::Curved;
    const Points r = core::reconstruct_path(p, segs, rp);
    e_before += core::distances_to_polyline(p, truth).mean_m;
    e_after += core::distances_to_polyline(r, truth).mean_m;
  }
  std::cout << "path-only reconstruction: mean error " << e_before / 10 * 1e3 << " -> "
            << e_after / 10 * 1e3 << " mm, ratio " << e_after / e_before
            << " (paper: 16.8/21.9 = 0.77)\n";
  EXPECT_LT(e_after, e_before);
}

TEST(Reconstruction, CircleAndLineOptionsProjectOntoTheFits) {
  std::mt19937_64 rng(8);
  const Points truth = arc(0.075, M_PI, random_pose(rng));
  const Points p = core::resample(add_hand_noise(truth, 0.5e-3, 0.05e-3, rng), 1.5e-3);
  const auto segs = core::segment_and_classify(p, {}, {});
  ASSERT_EQ(segs.size(), 1u);
  ASSERT_EQ(segs[0].kind, core::SegmentClass::CircularArc);
  const Points r = core::reconstruct_path(p, segs, {});
  for (const auto& x : r) EXPECT_LT(segs[0].circle.distance(x), 1e-9);
  EXPECT_LT(core::distances_to_polyline(r, truth).mean_m,
            core::distances_to_polyline(p, truth).mean_m);
  // β = 0 leaves the path as it was.
  core::ReconstructParams none;
  none.beta = 0.0;
  const Points same = core::reconstruct_path(p, segs, none);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_LT((same[i] - p[i]).norm(), 1e-15);
}

TEST(Reconstruction, CornerOfTwoLinesIsTheirIntersection) {
  std::mt19937_64 rng(9);
  const Eigen::Isometry3d T = random_pose(rng);
  const Points p = corner_path(90.0, T, rng);
  const auto segs = core::segment_and_classify(p, {}, {});
  ASSERT_EQ(segs.size(), 2u);
  const Points r = core::reconstruct_path(p, segs, {});
  EXPECT_LT((r[segs[0].last] - T * Eigen::Vector3d(0.1, 0, 0)).norm(), 1e-3);
}

TEST(PathStages, BadInputIsAClearErrorNamingTheStage) {
  auto stage_of = [](auto f) -> std::string {
    try {
      f();
    } catch (const core::StageError& e) {
      return e.stage();
    }
    return "no error";
  };
  EXPECT_EQ(stage_of([] { core::resample({}, 1.5e-3); }), "resample");
  EXPECT_EQ(stage_of([] { core::segment_and_classify({Eigen::Vector3d::Zero()}, {}, {}); }),
            "segment");
  const Points shortp = line(0.01, Eigen::Isometry3d::Identity());
  std::vector<core::Segment> segs(1);
  segs[0].last = shortp.size() - 1;
  EXPECT_EQ(stage_of([&] { core::reconstruct_path(shortp, segs, {}); }), "reconstruct");
  try {
    core::reconstruct_path(shortp, segs, {});
  } catch (const core::StageError& e) {
    EXPECT_NE(std::string(e.what()).find("shorter than the reconstruction radius"),
              std::string::npos);
  }
  EXPECT_EQ(stage_of([] { core::reconstruct_path({}, {}, {}); }), "reconstruct");
}

TEST(PipelineParams, EveryStageSectionIsReadAndValidated) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_string(
      "pipeline:\n"
      "  resample_mm: 1.0\n"
      "  filter: {measurement_sigma_mm: 0.05, accel_sigma_mm_s2: 1500, gate_sigma: 5}\n"
      "  segment: {method: pca, fve_radius_mm: 12}\n"
      "  classify: {fve2_max: 0.003}\n"
      "  reconstruct: {radius_mm: 15, degree: 3, beta: 0.5, circles: false}\n"
      "  program: {speed_mm_s: 25, approach_mm: 30}\n"
      "  cloud: {crop_radius_mm: 40, edge_fraction: 0.1}\n"
      "  registration: {initial_angle_deg: 3}\n"
      "  fusion: {alpha: 0.25, radius_mm: 15}\n",
      "p.yaml", d);
  const auto p = core::load_pipeline_params(root.section("pipeline"));
  EXPECT_TRUE(d->empty()) << d->issues()[0].str();
  EXPECT_DOUBLE_EQ(p.filter.measurement_sigma_m, 0.05e-3);
  EXPECT_DOUBLE_EQ(p.filter.accel_sigma_m_s2, 1.5);
  EXPECT_EQ(p.segment.method, core::SegmentParams::Method::Pca);
  EXPECT_DOUBLE_EQ(p.segment.fve_radius_m, 12e-3);
  EXPECT_DOUBLE_EQ(p.classify.fve2_max, 0.003);
  EXPECT_EQ(p.reconstruct.degree, 3);
  EXPECT_FALSE(p.reconstruct.circles);
  EXPECT_DOUBLE_EQ(p.program.speed_m_s, 0.025);
  EXPECT_DOUBLE_EQ(p.program.approach_m, 0.03);
  EXPECT_DOUBLE_EQ(p.cloud.crop_radius_m, 0.04);
  EXPECT_DOUBLE_EQ(p.cloud.edge_fraction, 0.1);
  EXPECT_NEAR(p.registration.initial_angle_rad, 3.0 * M_PI / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(p.fusion.alpha, 0.25);
  EXPECT_DOUBLE_EQ(p.fusion.radius_m, 0.015);

  auto d2 = std::make_shared<hal::ConfigDiagnostics>();
  auto bad = hal::ConfigSection::load_string(
      "pipeline:\n  segment: {method: spline}\n  reconstruct: {beta: 2, radiuss_mm: 3}\n", "b.yaml",
      d2);
  core::load_pipeline_params(bad.section("pipeline"));
  ASSERT_EQ(d2->issues().size(), 3u);
  EXPECT_EQ(d2->issues()[0].field, "pipeline.segment.method");
  EXPECT_EQ(d2->issues()[1].field, "pipeline.reconstruct.beta");
  EXPECT_EQ(d2->issues()[2].field, "pipeline.reconstruct.radiuss_mm");
}

namespace {
// A 250 mm straight edge (1001 points, x along it in T's frame) with the hand's triangular
// sideways slip, 2.5 mm out over 5 mm and back over 5 mm, centred at `slip_at_m`, and from
// `drift_from_m` on a drift across growing by `drift_m` every 40 mm.
Points slipped_edge(const Eigen::Isometry3d& T, double slip_at_m, double drift_from_m = 1.0,
                    double drift_m = 0.0) {
  Points p;
  for (int i = 0; i <= 1000; ++i) {
    const double x = 0.25 * i / 1000.0;
    const double u = std::abs(x - slip_at_m);
    double y = u < 0.005 ? 2.5e-3 * (1.0 - u / 0.005) : 0.0;
    if (x > drift_from_m) y += drift_m * (x - drift_from_m) / 0.04;
    p.push_back(T * Eigen::Vector3d(x, y, 0));
  }
  return p;
}

}  // namespace

// A slip of the hand (2.5 mm sideways and back over 10 mm) breaks a straight edge; the pieces
// lie on one line, so they are merged back into one straight segment. A real 30° corner
// stays broken (Segmentation.CornersBreakWithinTwoMillimetres).
TEST(Segmentation, CollinearStraightSegmentsAreMerged) {
  std::mt19937_64 rng(11);
  const Eigen::Isometry3d T = random_pose(rng);
  const Points p = slipped_edge(T, 0.155);
  const Points path = core::resample(add_hand_noise(p, 0.2e-3, 0.02e-3, rng), 1.5e-3);
  core::SegmentParams sp;
  core::ClassifyParams cp;
  cp.merge_collinear_rad = 0.0;
  const auto split = core::segment_and_classify(path, sp, cp);
  ASSERT_GE(split.size(), 2u) << "the slip must break the edge for this test to mean anything";
  for (const auto& s : split) EXPECT_EQ(s.kind, core::SegmentClass::Straight);
  cp.merge_collinear_rad = 5.0 * M_PI / 180.0;
  const auto merged = core::segment_and_classify(path, sp, cp);
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_EQ(merged[0].kind, core::SegmentClass::Straight);
  EXPECT_EQ(merged[0].first, 0u);
  EXPECT_EQ(merged[0].last, path.size() - 1);
  EXPECT_LT(merged[0].line.rms_m, cp.line_fit_max_m);
}

TEST(Fits, MedianIsTheUpperMiddleValue) {
  EXPECT_EQ(core::median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(core::median({4.0, 1.0, 3.0, 2.0}), 3.0);  // even count: the upper middle
  EXPECT_EQ(core::median({-1.0}), -1.0);
  EXPECT_THROW(core::median({}), std::invalid_argument);
}

// Two nearly collinear lines (a false break along one edge: the second 2° off and 0.5 mm
// across) meet 14 mm back along the first: the break point stays between its neighbours, and
// the reconstructed path never turns back over itself.
TEST(Reconstruction, ABreakBetweenNearlyParallelLinesDoesNotFoldThePath) {
  Points p;
  for (int i = 0; i <= 50; ++i) p.emplace_back(1e-3 * i, 0.0, 0.0);
  const double t = std::tan(2.0 * M_PI / 180.0);
  for (int i = 51; i <= 100; ++i) p.emplace_back(1e-3 * i, 0.5e-3 + 1e-3 * (i - 50) * t, 0.0);
  std::vector<core::Segment> segs(2);
  segs[0].first = 0, segs[0].last = 50, segs[1].first = 50, segs[1].last = 100;
  for (auto& s : segs) {
    s.kind = core::SegmentClass::Straight;
    s.line = core::fit_line(Points(p.begin() + static_cast<long>(s.first) + (s.first ? 1 : 0),
                                   p.begin() + static_cast<long>(s.last) + 1));
  }
  const Points r = core::reconstruct_path(p, segs, {});
  for (std::size_t i = 1; i < r.size(); ++i)
    EXPECT_GT((r[i] - r[i - 1]).x(), 0.0) << "the path turns back at point " << i;
  EXPECT_LT((r[50] - p[50]).norm(), 1e-3);
}

// A false break near the end of a straight edge leaves a short piece whose line the hand's drift
// turns by more than a few degrees (here 4 mm across over its last 40 mm: 5.7°). At the default
// merge angle (half the break test's 25.8°) the pieces are one straight segment again; at 5° they
// were not, and the corner of the two lines sent the path back over itself.
TEST(Segmentation, AShortPieceTheHandDriftedAcrossIsMergedBack) {
  std::mt19937_64 rng(12);
  const Eigen::Isometry3d T = random_pose(rng);
  // The slip that breaks the edge 45 mm from its end, and 4 mm of drift over the last 40 mm.
  const Points p = slipped_edge(T, 0.205, 0.21, 4e-3);
  const Points path = core::resample(add_hand_noise(p, 0.2e-3, 0.02e-3, rng), 1.5e-3);
  core::SegmentParams sp;
  core::ClassifyParams cp;
  cp.merge_collinear_rad = 5.0 * M_PI / 180.0;
  ASSERT_GE(core::segment_and_classify(path, sp, cp).size(), 2u)
      << "the slip must break the edge and the pieces differ by more than 5° for this test";
  const auto merged = core::segment_and_classify(path, sp, core::ClassifyParams{});
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_EQ(merged[0].kind, core::SegmentClass::Straight);
}
