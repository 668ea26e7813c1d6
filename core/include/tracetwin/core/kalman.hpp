// Kalman filtering and Rauch–Tung–Striebel smoothing of the pen tip (thesis §4.3).
//
// Model, per axis (eq. 4.3–4.4): state (position, velocity), x_{k+1} = F x_k + w with
// F = [1 dt; 0 1] and w the discrete white-noise-acceleration process noise
// Q = σa² [dt⁴/4 dt³/2; dt³/2 dt²]; measurement z = x + v, v ~ N(0, σm²).
// The covariance is kept as a Cholesky factor S (P = S Sᵀ), propagated with orthogonal
// (QR) array algorithms, so P stays symmetric positive definite (thesis: Thornton 1976).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/QR>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core {

/// One constant-velocity axis in square-root form. T is the scalar type (double in the
/// pipeline; float in tests that show the difference to the naive form).
template <class T>
struct SqrtCvAxis {
  using Vec = Eigen::Matrix<T, 2, 1>;
  using Mat = Eigen::Matrix<T, 2, 2>;
  Vec x = Vec::Zero();  ///< position, velocity
  Mat S = Mat::Zero();  ///< lower-triangular factor, P = S Sᵀ

  Mat covariance() const { return S * S.transpose(); }

  /// Time update over dt with acceleration noise sigma_a.
  void predict(T dt, T sigma_a) {
    Mat F;
    F << T(1), dt, T(0), T(1);
    Eigen::Matrix<T, 2, 3> A;
    A.template leftCols<2>() = F * S;
    A.col(2) << sigma_a * dt * dt / T(2), sigma_a * dt;  // Q = q qᵀ, q the column
    x = F * x;
    S = lower_factor<2, 3>(A);
  }

  /// Predicted innovation variance of a position measurement with noise sigma_m.
  T innovation_variance(T sigma_m) const { return S.row(0).squaredNorm() + sigma_m * sigma_m; }

  /// Measurement update with a position measurement z of noise sigma_m (array algorithm:
  /// triangularise [σm  H S; 0  S]; the post-array holds √Re, the gain K √Re and the new S).
  void update(T z, T sigma_m) {
    Eigen::Matrix<T, 3, 3> M = Eigen::Matrix<T, 3, 3>::Zero();
    M(0, 0) = sigma_m;
    M.template block<1, 2>(0, 1) = S.row(0);
    M.template block<2, 2>(1, 1) = S;
    const Eigen::Matrix<T, 3, 3> L = lower_factor<3, 3>(M);
    const T sqrt_re = L(0, 0);
    const Vec kbar = L.template block<2, 1>(1, 0);
    const T e = z - x(0);
    x += kbar * (e / sqrt_re);
    S = L.template block<2, 2>(1, 1);
  }

  /// Lower-triangular L with L Lᵀ = A Aᵀ and a non-negative diagonal, from a QR of Aᵀ.
  template <int R, int C>
  static Eigen::Matrix<T, R, R> lower_factor(const Eigen::Matrix<T, R, C>& A) {
    Eigen::HouseholderQR<Eigen::Matrix<T, C, R>> qr(A.transpose());
    Eigen::Matrix<T, R, R> L =
        qr.matrixQR().template topRows<R>().template triangularView<Eigen::Upper>().transpose();
    for (int j = 0; j < R; ++j) {
      if (L(j, j) < T(0)) L.col(j) = -L.col(j);
    }
    return L;
  }
};

/// The textbook (naive) covariance form of the same axis, P⁺ = (I − K H) P⁻; kept for the
/// test that shows why the square-root form is used.
template <class T>
struct NaiveCvAxis {
  using Vec = Eigen::Matrix<T, 2, 1>;
  using Mat = Eigen::Matrix<T, 2, 2>;
  Vec x = Vec::Zero();
  Mat P = Mat::Zero();
  void predict(T dt, T sigma_a) {
    Mat F;
    F << T(1), dt, T(0), T(1);
    Vec q(sigma_a * dt * dt / T(2), sigma_a * dt);
    x = F * x;
    P = F * P * F.transpose() + q * q.transpose();
  }
  void update(T z, T sigma_m) {
    const T re = P(0, 0) + sigma_m * sigma_m;
    const Vec K = P.col(0) / re;
    x += K * (z - x(0));
    Mat IKH = Mat::Identity();
    IKH.col(0) -= K;
    P = IKH * P;
  }
};

/// Parameters of the filter stage (`pipeline.filter`).
struct FilterParams {
  double measurement_sigma_m = 0.1e-3;  ///< σm, `measurement_sigma_mm`; estimate it from a
                                        ///< static recording, see estimate_static_noise()
  double accel_sigma_m_s2 = 2.0;        ///< σa, `accel_sigma_mm_s2`: the hand's acceleration
  double gate_sigma = 6.0;              ///< `gate_sigma`: a sample whose 3D innovation has
                                        ///< Mahalanobis distance above this is an outlier
  double initial_speed_sigma_m_s =
      0.5;  ///< `initial_speed_sigma_mm_s`: prior on the first velocity
};

/// A time-stamped tip position; invalid samples (tracking lost) keep their time.
struct TipSample {
  double time_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  bool valid = false;
};

enum class SampleStatus : std::uint8_t {
  Measured,  ///< the measurement was used
  Outlier,   ///< beyond the gate: replaced by the prediction
  Missing,   ///< invalid sample: replaced by the prediction
};

struct FilteredPath {
  std::vector<double> times_s;
  Points positions;                         ///< smoothed (RTS) positions
  std::vector<Eigen::Vector3d> velocities;  ///< smoothed velocities, m/s
  Points filtered;                          ///< forward-filter positions (they lag)
  std::vector<SampleStatus> status;
  std::size_t first_sample = 0;  ///< index in the input of positions[0] (leading invalid
                                 ///< samples cannot be estimated and are not output, nor
                                 ///< leading outliers: see smooth_path)
  std::size_t outliers = 0;      ///< gated samples, leading outliers included
  std::size_t missing = 0;
};

/// Forward Kalman filter with outlier gating, then the RTS smoother backwards. The filter
/// starts at the first valid sample within max(1 mm, 3× the median spread) of the median of
/// the first 15 valid samples (valid samples before it are leading outliers). The output
/// spans that sample to the last valid one; gaps and outliers inside are filled from the
/// model. Throws StageError("filter", ...) for empty input, no valid sample, or times that
/// do not increase.
FilteredPath smooth_path(const std::vector<TipSample>& samples, const FilterParams& params);

/// Measurement noise from a static recording (thesis Fig. 4.4): per-axis standard deviation
/// of the valid samples, and the normalised autocorrelation at lags 1..max_lag with the 95 %
/// whiteness bound 1.96/√N. Use `sigma_m.maxCoeff()` as measurement_sigma_m.
struct StaticNoiseEstimate {
  Eigen::Vector3d sigma_m = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> autocorrelation;  ///< lag 1..max_lag, per axis
  double whiteness_bound = 0.0;
  bool white = false;  ///< at most 5 % of the lags (per axis) outside the bound
  std::size_t samples = 0;
};
StaticNoiseEstimate estimate_static_noise(const std::vector<TipSample>& samples,
                                          std::size_t max_lag = 20);

}  // namespace tracetwin::core
