// The filter stage (thesis §4.3): square-root Kalman filter, outlier gating, RTS smoother.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/kalman.hpp"
#include "tracetwin/core/path.hpp"

using namespace tracetwin;
using core::SampleStatus;
using core::TipSample;

namespace {
// A pen tip moving on a circle of radius 60 mm with speed varying 20–60 mm/s: smooth truth.
struct Truth {
  double R = 0.06;
  double phase(double t) const { return (0.04 * t + 0.02 / 0.8 * std::sin(0.8 * t)) / R; }
  Eigen::Vector3d pos(double t) const {
    const double a = phase(t);
    return {0.5 + R * std::cos(a), 0.2 + R * std::sin(a), 0.8 + 0.01 * std::sin(0.3 * t)};
  }
};

struct Recording {
  std::vector<TipSample> samples;
  std::vector<Eigen::Vector3d> truth;
  std::vector<bool> spike, gap;
};

// 120 Hz for `seconds`, white noise sigma, 1 % spikes of 50 mm, one 0.5 s gap at t = 4 s.
// (The truth's acceleration is about 30 mm/s².)
Recording record(double seconds, double sigma, std::uint64_t seed) {
  Truth tr;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Recording r;
  const int N = static_cast<int>(seconds * 120.0);
  for (int k = 0; k < N; ++k) {
    const double t = k / 120.0;
    TipSample s;
    s.time_s = t;
    const Eigen::Vector3d x = tr.pos(t);
    const bool in_gap = t >= 4.0 && t < 4.5;
    const bool is_spike = !in_gap && k > 10 && u(rng) < 0.01;
    s.valid = !in_gap;
    s.position = x + sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
    if (is_spike) s.position += 0.05 * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    r.samples.push_back(s);
    r.truth.push_back(x);
    r.spike.push_back(is_spike);
    r.gap.push_back(in_gap);
  }
  return r;
}

double rms(const std::vector<double>& e) {
  double s = 0;
  for (double x : e) s += x * x;
  return std::sqrt(s / static_cast<double>(e.size()));
}
}  // namespace

TEST(Smoother, BeatsRawAndFilterHasNoLagAndRejectsSpikes) {
  const double sigma = 0.2e-3;
  const Recording r = record(60.0, sigma, 7);
  core::FilterParams p;
  p.measurement_sigma_m = sigma;
  p.accel_sigma_m_s2 = 0.05;
  const core::FilteredPath f = core::smooth_path(r.samples, p);
  ASSERT_EQ(f.first_sample, 0u);
  ASSERT_EQ(f.positions.size(), r.samples.size());
  Truth tr;
  std::vector<double> raw_err, smooth_err, filt_err;
  double max_spike_err = 0.0, max_err = 0.0;
  std::size_t spikes = 0, flagged = 0;
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    const Eigen::Vector3d es = f.positions[k] - r.truth[k], ef = f.filtered[k] - r.truth[k];
    const double t = r.samples[k].time_s;
    // Away from the start (the filter settles) and the gap (the forward filter extrapolates
    // through it on its own; the gap is checked below).
    if (t > 0.5 && !(t > 3.9 && t < 5.0)) {
      smooth_err.push_back(es.norm());
      filt_err.push_back(ef.norm());
      if (r.samples[k].valid && !r.spike[k])
        raw_err.push_back((r.samples[k].position - r.truth[k]).norm());
    }
    max_err = std::max(max_err, es.norm());
    if (r.spike[k]) {
      ++spikes;
      max_spike_err = std::max(max_spike_err, es.norm());
      if (f.status[k] == SampleStatus::Outlier) ++flagged;
    }
    if (r.gap[k]) {
      EXPECT_EQ(f.status[k], SampleStatus::Missing);
    }
  }
  const double raw = rms(raw_err), sm = rms(smooth_err), fi = rms(filt_err);
  std::cout << "RMS error: raw " << raw * 1e3 << " mm, forward filter " << fi * 1e3
            << " mm, smoother " << sm * 1e3 << " mm; spikes " << spikes << " flagged " << flagged
            << ", max error at a spike " << max_spike_err * 1e3 << " mm, max error "
            << max_err * 1e3 << " mm\n";
  EXPECT_LT(sm, raw);
  EXPECT_LT(sm, fi);
  EXPECT_GT(spikes, 40u);
  EXPECT_EQ(flagged, spikes) << "every 50 mm spike is gated out";
  EXPECT_LT(max_spike_err, 5 * sigma) << "no spike survives";
  EXPECT_EQ(f.outliers, spikes);
  EXPECT_EQ(f.missing, 60u);
  // Across the 0.5 s gap the smoother bridges the circle: its sagitta over 20 mm is ~0.8 mm.
  EXPECT_LT(max_err, 2e-3);
}

TEST(Smoother, ZeroPhaseLagWhereTheForwardFilterLags) {
  // x = A sin(ωt) at 1 Hz, 20 mm amplitude. Fit a·sin + b·cos + c to each estimate; its phase
  // against the truth's is the lag. The causal filter trails; the RTS smoother does not.
  const double w = 2 * M_PI, A = 0.02, sigma = 0.2e-3;
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TipSample> s(120 * 20);
  for (std::size_t k = 0; k < s.size(); ++k) {
    s[k].time_s = k / 120.0;
    s[k].valid = true;
    s[k].position = Eigen::Vector3d(A * std::sin(w * s[k].time_s), 0, 0) +
                    sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  core::FilterParams p;
  p.measurement_sigma_m = sigma;
  p.accel_sigma_m_s2 = 0.5;
  const auto f = core::smooth_path(s, p);
  auto lag_of = [&](const core::Points& est) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(est.size()) - 240, 3);
    Eigen::VectorXd y(M.rows());
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      const double t = s[static_cast<std::size_t>(i) + 240].time_s;
      M.row(i) << std::sin(w * t), std::cos(w * t), 1.0;
      y(i) = est[static_cast<std::size_t>(i) + 240].x();
    }
    const Eigen::Vector3d c = M.colPivHouseholderQr().solve(y);
    return -std::atan2(c(1), c(0)) / w;  // seconds the estimate trails the truth
  };
  const double lag_f = lag_of(f.filtered), lag_s = lag_of(f.positions);
  std::cout << "lag at 1 Hz: forward filter " << lag_f * 1e3 << " ms, smoother " << lag_s * 1e3
            << " ms\n";
  EXPECT_GT(lag_f, 0.2e-3) << "a causal filter trails";
  EXPECT_LT(std::abs(lag_s), 0.05 * lag_f);
}

TEST(Smoother, LeadingAndTrailingInvalidSamplesAreNotInvented) {
  Recording r = record(2.0, 0.1e-3, 3);
  for (int k = 0; k < 10; ++k) r.samples[k].valid = false;
  for (std::size_t k = r.samples.size() - 5; k < r.samples.size(); ++k) r.samples[k].valid = false;
  const auto f = core::smooth_path(r.samples, core::FilterParams{});
  EXPECT_EQ(f.first_sample, 10u);
  EXPECT_EQ(f.positions.size(), r.samples.size() - 15);
  EXPECT_DOUBLE_EQ(f.times_s.front(), r.samples[10].time_s);
}

// A ghost marker on the very first sample (8 mm off) while the pen is held still: the filter
// must not start there (it would gate the good samples after it and the path would begin with
// a spike); the sample is a leading outlier and is not output.
TEST(Smoother, ALeadingOutlierIsNotWhereTheFilterStarts) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 0.05e-3);
  std::vector<TipSample> s;
  const Eigen::Vector3d p0(0.5, 0.2, 0.8);
  for (int k = 0; k < 240; ++k) {
    const double t = k / 120.0;
    const double x = t < 0.5 ? 0.0 : 0.04 * (t - 0.5);  // still for 0.5 s, then 40 mm/s
    s.push_back({t, p0 + Eigen::Vector3d(x + n(rng), n(rng), n(rng)), true});
  }
  s[0].position += Eigen::Vector3d(0.0, 0.008, 0.0);
  const core::FilteredPath f = core::smooth_path(s, core::FilterParams{});
  EXPECT_EQ(f.first_sample, 1u);
  EXPECT_EQ(f.outliers, 1u);
  ASSERT_EQ(f.positions.size(), s.size() - 1);
  double worst = 0.0;
  for (std::size_t k = 0; k < f.positions.size(); ++k) {
    const double t = f.times_s[k];
    const Eigen::Vector3d truth = p0 + Eigen::Vector3d(t < 0.5 ? 0.0 : 0.04 * (t - 0.5), 0, 0);
    worst = std::max(worst, (f.positions[k] - truth).norm());
  }
  EXPECT_LT(worst, 0.3e-3);  // no spike (σ 0.05 mm; the start of the motion is a kink)
  // Without the outlier nothing is dropped.
  s[0].position -= Eigen::Vector3d(0.0, 0.008, 0.0);
  EXPECT_EQ(core::smooth_path(s, core::FilterParams{}).first_sample, 0u);
}

TEST(Smoother, BadInputNamesTheStage) {
  const core::FilterParams p;
  try {
    core::smooth_path({}, p);
    FAIL();
  } catch (const core::StageError& e) {
    EXPECT_EQ(e.stage(), "filter");
  }
  std::vector<TipSample> none(20);
  for (int k = 0; k < 20; ++k) none[k].time_s = k / 120.0;
  try {
    core::smooth_path(none, p);
    FAIL();
  } catch (const core::StageError& e) {
    EXPECT_EQ(e.stage(), "filter");
    EXPECT_NE(std::string(e.what()).find("all 20 samples are invalid"), std::string::npos);
  }
  std::vector<TipSample> back(3);
  for (auto& s : back) s.valid = true;
  back[0].time_s = 1.0, back[1].time_s = 2.0, back[2].time_s = 1.5;
  EXPECT_THROW(core::smooth_path(back, p), core::StageError);
}

namespace {
// Positive definite: the symmetric part has positive diagonal and determinant (computed in
// double so the check itself adds no round-off).
bool positive_definite(const Eigen::Matrix<float, 2, 2>& Pf) {
  const Eigen::Matrix2d P = Pf.cast<double>();
  const Eigen::Matrix2d Ps = 0.5 * (P + P.transpose());
  return Ps(0, 0) > 0 && Ps(1, 1) > 0 && Ps.determinant() > 0;
}
bool symmetric(const Eigen::Matrix<float, 2, 2>& P) {
  return P(0, 1) == P(1, 0);
}
}  // namespace

TEST(Smoother, SquareRootCovarianceStaysSpdWhereTheNaiveFormFails) {
  // 10^6 steps at 120 Hz, a very precise sensor and almost no process noise, in single
  // precision where round-off shows quickly. The naive form P = (I − K H) P loses symmetry and
  // definiteness; the square-root form cannot, by construction.
  const float dt = 1.0f / 120.0f, sigma_a = 1e-7f, sigma_m = 1e-5f;
  core::SqrtCvAxis<float> sq;
  core::NaiveCvAxis<float> nv;
  sq.S << 1.0f, 0.0f, 0.0f, 1.0f;
  nv.P = Eigen::Matrix2f::Identity();
  std::mt19937_64 rng(5);
  std::normal_distribution<float> n(0.0f, 1.0f);
  long naive_failed_at = -1, sqrt_failed_at = -1, naive_failures = 0, naive_asymmetric = 0;
  for (long k = 0; k < 1000000; ++k) {
    const float z = 0.3f + sigma_m * n(rng);
    sq.predict(dt, sigma_a);
    sq.update(z, sigma_m);
    nv.predict(dt, sigma_a);
    nv.update(z, sigma_m);
    const Eigen::Matrix2f Psq = sq.covariance();
    if (sqrt_failed_at < 0 && (!positive_definite(Psq) || !symmetric(Psq))) sqrt_failed_at = k;
    if (!positive_definite(nv.P)) {
      if (naive_failed_at < 0) naive_failed_at = k;
      ++naive_failures;
    }
    if (!symmetric(nv.P)) ++naive_asymmetric;
  }
  std::cout << "naive form: not positive definite first at step " << naive_failed_at << ", in "
            << naive_failures << " of 10^6 steps; asymmetric in " << naive_asymmetric
            << "; square-root form failed at: " << sqrt_failed_at << " (-1 = never)\n";
  EXPECT_EQ(sqrt_failed_at, -1);
  EXPECT_GE(naive_failed_at, 0) << "the naive form was expected to fail here";
  EXPECT_TRUE(std::isfinite(sq.x(0)));
  EXPECT_NEAR(sq.x(0), 0.3f, 1e-4f);
}

TEST(StaticNoise, EstimatesSigmaAndWhiteness) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TipSample> s(6000);
  for (std::size_t k = 0; k < s.size(); ++k) {
    s[k].time_s = k / 120.0;
    s[k].valid = true;
    s[k].position = Eigen::Vector3d(1, 2, 3) +
                    Eigen::Vector3d(0.02e-3 * n(rng), 0.01e-3 * n(rng), 0.03e-3 * n(rng));
  }
  const auto e = core::estimate_static_noise(s);
  EXPECT_NEAR(e.sigma_m.x(), 0.02e-3, 0.002e-3);
  EXPECT_NEAR(e.sigma_m.y(), 0.01e-3, 0.001e-3);
  EXPECT_NEAR(e.sigma_m.z(), 0.03e-3, 0.003e-3);
  EXPECT_TRUE(e.white);
  // A random walk is not white.
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  for (auto& x : s) {
    w += 1e-6 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    x.position = w;
  }
  EXPECT_FALSE(core::estimate_static_noise(s).white);
}
