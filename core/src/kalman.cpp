#include "tracetwin/core/kalman.hpp"

#include <algorithm>
#include <array>
#include <sstream>

#include "tracetwin/core/errors.hpp"

namespace tracetwin::core {

namespace {
using Axis = SqrtCvAxis<double>;

// The valid samples' span [first, last] with increasing times; throws StageError otherwise.
void valid_span(const std::vector<TipSample>& samples, std::size_t& first, std::size_t& last) {
  first = samples.size(), last = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (samples[i].valid) {
      first = std::min(first, i);
      last = i;
    }
  }
  if (first == samples.size()) {
    throw StageError("filter", "all " + std::to_string(samples.size()) +
                                   " samples are invalid: the pen was never tracked");
  }
  for (std::size_t i = first + 1; i <= last; ++i) {
    if (!(samples[i].time_s > samples[i - 1].time_s)) {
      std::ostringstream s;
      s << "sample times must increase: sample " << i << " at " << samples[i].time_s
        << " s follows " << samples[i - 1].time_s << " s";
      throw StageError("filter", s.str());
    }
  }
}

// The filter starts at its first measurement with the measurement's small σ: started on an
// outlier (a ghost marker, a flipped body) it gates the good samples that follow and the path
// begins with a spike. It starts instead at the first valid sample near the median of the
// first 15 valid ones (within 3× their median spread, at least 1 mm); those before it are
// outliers, not output, as leading invalid samples are. Moves `first` there; returns how many
// valid samples it passed.
std::size_t skip_leading_outliers(const std::vector<TipSample>& samples, std::size_t& first,
                                  std::size_t last) {
  std::vector<std::size_t> head;
  for (std::size_t i = first; i <= last && head.size() < 15; ++i)
    if (samples[i].valid) head.push_back(i);
  Eigen::Vector3d med;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (auto i : head) v.push_back(samples[i].position[a]);
    med[a] = median(v);
  }
  std::vector<double> d;
  for (auto i : head) d.push_back((samples[i].position - med).norm());
  const double tol = std::max(1e-3, 3.0 * median(d));
  std::size_t skipped = 0;
  for (std::size_t k = 0; k < head.size(); ++k) {
    if (d[k] <= tol) {
      first = head[k];
      break;
    }
    ++skipped;
  }
  return skipped;
}

// Rauch–Tung–Striebel: x_s(k) = x_f(k) + C (x_s(k+1) − x_p(k+1)), C = P_f Fᵀ P_p(k+1)⁻¹, over
// the filtered and predicted states of samples[first ...].
std::vector<std::array<Eigen::Vector2d, 3>> rts_smoothed(
    const std::vector<TipSample>& samples, std::size_t first,
    const std::vector<std::array<Axis, 3>>& filt, const std::vector<std::array<Axis, 3>>& pred) {
  const std::size_t n = filt.size();
  std::vector<std::array<Eigen::Vector2d, 3>> xs(n);
  for (int a = 0; a < 3; ++a) xs[n - 1][a] = filt[n - 1][a].x;
  for (std::size_t k = n - 1; k-- > 0;) {
    const double dt = samples[first + k + 1].time_s - samples[first + k].time_s;
    Eigen::Matrix2d F;
    F << 1.0, dt, 0.0, 1.0;
    for (int a = 0; a < 3; ++a) {
      const Eigen::Matrix2d Pf = filt[k][a].covariance();
      const Eigen::Matrix2d& Sp = pred[k + 1][a].S;
      // C = X (Sp Spᵀ)⁻¹ with X = Pf Fᵀ: solve with the triangular factor, never inverting P.
      const Eigen::Matrix2d X = Pf * F.transpose();
      const Eigen::Matrix2d Y = Sp.triangularView<Eigen::Lower>().solve(X.transpose());
      const Eigen::Matrix2d Ct = Sp.transpose().triangularView<Eigen::Upper>().solve(Y);
      xs[k][a] = filt[k][a].x + Ct.transpose() * (xs[k + 1][a] - pred[k + 1][a].x);
    }
  }
  return xs;
}
}  // namespace

FilteredPath smooth_path(const std::vector<TipSample>& samples, const FilterParams& p) {
  if (samples.empty()) throw StageError("filter", "no samples: the demonstration is empty");
  std::size_t first = 0, last = 0;
  valid_span(samples, first, last);
  const std::size_t leading_outliers = skip_leading_outliers(samples, first, last);
  const std::size_t n = last - first + 1;
  std::array<Axis, 3> axis;
  const double sm = p.measurement_sigma_m, sa = p.accel_sigma_m_s2;
  for (int a = 0; a < 3; ++a) {
    axis[a].x << samples[first].position[a], 0.0;
    axis[a].S << sm, 0.0, 0.0, p.initial_speed_sigma_m_s;
  }
  // Stored for the backward pass: filtered and predicted states and factors.
  std::vector<std::array<Axis, 3>> filt(n), pred(n);
  FilteredPath out;
  out.first_sample = first;
  out.outliers = leading_outliers;
  out.status.resize(n, SampleStatus::Measured);
  const double gate2 = p.gate_sigma * p.gate_sigma;
  for (std::size_t k = 0; k < n; ++k) {
    const TipSample& s = samples[first + k];
    if (k > 0) {
      const double dt = s.time_s - samples[first + k - 1].time_s;
      for (auto& ax : axis) ax.predict(dt, sa);
    }
    pred[k] = axis;
    if (k == 0) {
      filt[k] = axis;  // initialised at the first measurement
      continue;
    }
    if (!s.valid) {
      out.status[k] = SampleStatus::Missing;
      ++out.missing;
    } else {
      double d2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double e = s.position[a] - axis[a].x(0);
        d2 += e * e / axis[a].innovation_variance(sm);
      }
      if (d2 > gate2) {
        out.status[k] = SampleStatus::Outlier;
        ++out.outliers;
      } else {
        for (int a = 0; a < 3; ++a) axis[a].update(s.position[a], sm);
      }
    }
    filt[k] = axis;
  }
  const auto xs = rts_smoothed(samples, first, filt, pred);
  out.times_s.resize(n);
  out.positions.resize(n);
  out.velocities.resize(n);
  out.filtered.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    out.times_s[k] = samples[first + k].time_s;
    for (int a = 0; a < 3; ++a) {
      out.positions[k][a] = xs[k][a](0);
      out.velocities[k][a] = xs[k][a](1);
      out.filtered[k][a] = filt[k][a].x(0);
    }
  }
  return out;
}

StaticNoiseEstimate estimate_static_noise(const std::vector<TipSample>& samples,
                                          std::size_t max_lag) {
  std::vector<Eigen::Vector3d> v;
  for (const auto& s : samples) {
    if (s.valid) v.push_back(s.position);
  }
  if (v.size() < max_lag + 10) {
    throw StageError("filter", "a static recording needs at least " + std::to_string(max_lag + 10) +
                                   " valid samples, got " + std::to_string(v.size()));
  }
  StaticNoiseEstimate e;
  e.samples = v.size();
  const double n = static_cast<double>(v.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : v) mean += x;
  mean /= n;
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (const auto& x : v) var += (x - mean).cwiseAbs2();
  var /= n;
  e.sigma_m = (var * n / (n - 1.0)).cwiseSqrt();
  e.whiteness_bound = 1.96 / std::sqrt(n);
  Eigen::Vector3i outside = Eigen::Vector3i::Zero();
  for (std::size_t lag = 1; lag <= max_lag; ++lag) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (std::size_t i = lag; i < v.size(); ++i) {
      c += (v[i] - mean).cwiseProduct(v[i - lag] - mean);
    }
    c = (c / n).cwiseQuotient(var.cwiseMax(1e-300));
    e.autocorrelation.push_back(c);
    for (int a = 0; a < 3; ++a) outside[a] += std::abs(c[a]) > e.whiteness_bound ? 1 : 0;
  }
  const int allowed = std::max(1, static_cast<int>(0.05 * static_cast<double>(max_lag) + 0.5));
  e.white = outside.maxCoeff() <= allowed;
  return e;
}

}  // namespace tracetwin::core
