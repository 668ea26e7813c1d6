#include "tracetwin/core/hand_eye.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>

#include <Eigen/Dense>
#include "point_index.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/core/scanning.hpp"

namespace tracetwin::core {

namespace {
using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Vector6d = Eigen::Matrix<double, 6, 1>;
constexpr const char* kStage = "scanner calibration";
// A rotation's lever (m): what a turn of the mount moves a point at the stand-off by.
constexpr double kLever = 0.55;
// A thinning cell's depths may spread this far (a surface facing the camera up to ~75° across a
// 4 mm cell, plus ±4σ of a frame's noise at 1 m, REFERENCE.md section 2); beyond, it straddles
// a depth step.
constexpr double kCellDepthSpan = 0.03;
// The smallest share of the best-constrained direction's information any direction must have:
// 1e-6 is a direction a thousand times (√) less certain.
constexpr double kMinConditioning = 1e-6;
// A view is left out when it disagrees with the others this many times more than the median
// view (weighted RMS over its matches). On the twin the views of one calibration spread by
// ±15 % around their median; a view whose tracked pose was off by 0.1° stood at 1.8×.
constexpr double kViewOutlier = 1.5;
// A match's two normals may differ by at most 30° (the same face seen from two views).
const double kMatchNormalCos = std::cos(30.0 * M_PI / 180.0);
// What the focal scale and the radial distortion move a point by, per unit, at the stand-off:
// a point 0.2 m off the axis; ρ²·z² at an image corner (ρ² ≈ 0.48 for 640×480 at 580 px).
constexpr double kFocalLever = 0.2;
constexpr double kRadialLever = 0.48 * 0.55 * 0.55;

bool small(const Eigen::VectorXd& step, double eps) {
  if (step.head<3>().norm() >= eps || step.segment<3>(3).norm() >= eps) return false;
  return step.size() <= 6 ||
         (std::abs(step[6]) * kFocalLever < eps && step.segment<2>(7).norm() * kLever < eps &&
          std::abs(step[9]) * kRadialLever < eps);
}

struct ViewData {
  Points p;                   // thinned points, camera frame
  std::vector<Vector3d> n;    // unit normals toward the camera
  std::vector<char> usable;   // smooth and not at grazing incidence: may be matched into
  std::vector<double> var;    // relative depth variance, ∝ z⁴ (σ ∝ z², REFERENCE.md section 2)
  detail::PointIndex index;
  Isometry3d T;               // T_tracker_body
};

// Thinning: the points of each cell become their centroid. Cells are cubes `voxel` wide in the
// camera frame, or (angular) cells of the image `voxel` wide at the stand-off
// (HandEyeParams::angular_thinning); an image cell whose depths spread over more than
// kCellDepthSpan straddles a depth step and is left out.
Points thin(const Points& in, double voxel, double max_range, bool angular) {
  struct Cell {
    Vector3d sum = Vector3d::Zero();
    double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
    int count = 0;
  };
  const double a = voxel / kLever;  // the cell's angle
  std::unordered_map<std::uint64_t, Cell> cells;
  std::vector<std::uint64_t> order;
  for (const auto& x : in) {
    if (!x.allFinite() || x.z() <= 0.0 || x.norm() > max_range) continue;
    const auto key = [](double v, double size) {
      return static_cast<std::uint64_t>(std::floor(v / size) + (1 << 20)) & 0x1FFFFF;
    };
    const std::uint64_t k = angular ? key(x.x() / x.z(), a) | key(x.y() / x.z(), a) << 21
                                    : key(x.x(), voxel) | key(x.y(), voxel) << 21 |
                                          key(x.z(), voxel) << 42;
    auto [it, fresh] = cells.try_emplace(k);
    if (fresh) order.push_back(k);
    Cell& c = it->second;
    c.sum += x;
    c.zmin = std::min(c.zmin, x.z());
    c.zmax = std::max(c.zmax, x.z());
    ++c.count;
  }
  Points out;
  out.reserve(order.size());
  for (const auto k : order) {
    const Cell& c = cells[k];
    if (!angular || c.zmax - c.zmin <= kCellDepthSpan) out.push_back(c.sum / c.count);
  }
  return out;
}

void prepare(ViewData& v, const HandEyeParams& prm) {
  v.index.build(v.p);
  const int k = std::min<int>(prm.neighbours, static_cast<int>(v.p.size()));
  std::vector<int> nb;
  std::vector<float> nd;
  v.index.knn(v.p, k, nb, nd);
  v.n.assign(v.p.size(), Vector3d::UnitZ());
  v.usable.assign(v.p.size(), 0);
  v.var.assign(v.p.size(), 1.0);
  std::vector<double> curvature(v.p.size(), 1.0);
  // Each point's normal on its own (both cores).
#pragma omp parallel for schedule(dynamic, 64) num_threads(2)
  for (std::size_t i = 0; i < v.p.size(); ++i) {
    const double z = v.p[i].z() / 0.55;
    v.var[i] = z * z * z * z;
    const auto first = nb.begin() + static_cast<std::ptrdiff_t>(i * static_cast<std::size_t>(k));
    const std::vector<int> idx(first, std::find(first, first + k, -1));
    if (idx.size() < 5) continue;
    Vector3d mean = Vector3d::Zero();
    for (const int j : idx) mean += v.p[static_cast<std::size_t>(j)];
    mean /= static_cast<double>(idx.size());
    Matrix3d C = Matrix3d::Zero();
    for (const int j : idx) {
      const Vector3d d = v.p[static_cast<std::size_t>(j)] - mean;
      C += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Matrix3d> es(C);
    const double total = es.eigenvalues().sum();
    Vector3d n = es.eigenvectors().col(0);
    if (n.dot(v.p[i]) > 0.0) n = -n;  // toward the camera at the origin
    v.n[i] = n;
    curvature[i] = total > 0.0 ? es.eigenvalues()[0] / total : 1.0;
    const double incidence = -n.dot(v.p[i].normalized());
    v.usable[i] = incidence >= prm.min_incidence_cos;
  }
  // Smooth: under max_curvature and under 3× the view's median (its noise on a plane), so that
  // the patches across an edge, whose normals lean, are left out whatever the noise.
  std::vector<double> sorted = curvature;
  const double lim = std::min(prm.max_curvature, 3.0 * median(sorted));
  for (std::size_t i = 0; i < v.p.size(); ++i) v.usable[i] = v.usable[i] && curvature[i] < lim;
}

// The unknowns: the mount X (6, as a turn and shift composed after it) and, with params.depth,
// the camera's focal scale and radial distortion.
struct Model {
  Isometry3d X;
  DepthCorrection c;
};

Model perturbed(const Model& m, const Eigen::VectorXd& d) {
  Isometry3d D = Isometry3d::Identity();
  const Vector3d w = d.segment<3>(3);
  if (w.norm() > 0.0) D.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  D.translation() = d.head<3>();
  Model out{m.X * D, m.c};
  if (d.size() > 6) {
    out.c.focal_scale += d[6];
    out.c.principal += d.segment<2>(7);
    out.c.radial_per_m += d[9];
  }
  return out;
}

struct Match {
  std::size_t i, j;  // views: point of i matched onto the surface of j
  Vector3d p;        // in view i's camera frame, as the device gave it
  Vector3d s, n;     // view j's point (as given) and normal, its camera frame
  double w;          // 1 / relative variance
};

// Residuals n·(X⁻¹ T_j⁻¹ T_i X C(p) − C(s)) for the matches with the model (X, C).
Eigen::VectorXd residuals(const std::vector<Match>& m, const std::vector<ViewData>& v,
                          const Model& model) {
  const Isometry3d Xi = model.X.inverse();
  const std::size_t V = v.size();
  std::vector<Isometry3d> M(V * V);
  for (std::size_t i = 0; i < V; ++i)
    for (std::size_t j = 0; j < V; ++j) M[i * V + j] = Xi * v[j].T.inverse() * v[i].T * model.X;
  Eigen::VectorXd r(static_cast<Eigen::Index>(m.size()));
  for (std::size_t k = 0; k < m.size(); ++k)
    r[static_cast<Eigen::Index>(k)] =
        m[k].n.dot(M[m[k].i * V + m[k].j] * model.c.apply(m[k].p) - model.c.apply(m[k].s));
  return r;
}

std::vector<Match> match(const std::vector<ViewData>& v, const std::vector<char>& use,
                         const Model& model, double reach, const HandEyeParams& prm) {
  const Isometry3d Xi = model.X.inverse();
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i < v.size(); ++i)
    for (std::size_t j = 0; j < v.size(); ++j)
      if (i != j && use[i] && use[j]) pairs.emplace_back(i, j);
  // Each pair of views on its own (both cores; the kd-trees are only read), the matches put
  // together in the pairs' order: the same matches as one after the other.
  std::vector<std::vector<Match>> per_pair(pairs.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(2)
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [i, j] = pairs[k];
    const std::size_t step = std::max<std::size_t>(1, v[i].p.size() / prm.samples_per_pair);
    const Isometry3d M = Xi * v[j].T.inverse() * v[i].T * model.X;
    // The sampled points of view i, into view j's frame and back to where the device would have
    // put them there, searched in view j at once.
    std::vector<std::size_t> from;
    Points queries;
    for (std::size_t a = (i * 7 + j) % step; a < v[i].p.size(); a += step) {
      if (!v[i].usable[a]) continue;
      from.push_back(a);
      queries.push_back(model.c.unapply(M * model.c.apply(v[i].p[a])));
    }
    std::vector<int> nearest;
    std::vector<float> sqr_dist;
    v[j].index.knn(queries, 1, nearest, sqr_dist, 1);
    for (std::size_t q = 0; q < from.size(); ++q) {
      const std::size_t a = from[q];
      if (nearest[q] < 0 || sqr_dist[q] > reach * reach) continue;
      const auto b = static_cast<std::size_t>(nearest[q]);
      if (!v[j].usable[b]) continue;
      if ((M.linear() * v[i].n[a]).dot(v[j].n[b]) < kMatchNormalCos) continue;
      per_pair[k].push_back(
          {i, j, v[i].p[a], v[j].p[b], v[j].n[b], 1.0 / (v[i].var[a] + v[j].var[b])});
    }
  }
  std::vector<Match> out;
  for (auto& m : per_pair) out.insert(out.end(), m.begin(), m.end());
  return out;
}
}  // namespace

namespace {
// The fit's state over its rounds: the views, which are used, the model, the last matches and
// the last Gauss-Newton step's residuals r, weights w and normal matrix H.
class HandEyeFit {
 public:
  HandEyeFit(std::vector<ViewData> views, const Model& start, const HandEyeParams& prm)
      : v(std::move(views)), X(start), P(prm.depth ? 10 : 6), use(v.size(), 1), prm_(prm) {}

  // Matching and stepping until the reach is down to end_pair and the steps are small
  // (nearest neighbours can flip between two sets at the noise level: at most 5 rounds
  // there), then Gauss-Newton on the last matches to the end; the figures at the result.
  void solve(HandEyeCalibration& c) {
    double reach = prm_.start_pair_m;
    int final_rounds = 0;
    for (c.iterations = 1;; ++c.iterations) {
      if (c.iterations > prm_.max_iterations)
        throw StageError(
            kStage, "did not converge in " + std::to_string(prm_.max_iterations) + " iterations");
      m = match(v, use, X, reach, prm_);
      if (m.size() < 200) {
        std::ostringstream e;
        e << "only " << m.size() << " point pairs between the views within " << reach * 1e3
          << " mm: the views do not overlap, or the mount is far from its starting guess";
        throw StageError(kStage, e.str());
      }
      const Eigen::VectorXd step = gauss_newton();
      if (c.iterations == 1) c.initial_rms_m = weighted_rms();
      X = perturbed(X, step);
      const double next_reach = std::max(prm_.end_pair_m, std::min(reach, 4.0 * weighted_rms()));
      const bool at_end = next_reach >= reach;
      reach = next_reach;
      if (!at_end) continue;
      if (small(step, 1e-5) || ++final_rounds >= 5) break;
    }
    for (int k = 0; k < 20; ++k) {
      const Eigen::VectorXd step = gauss_newton();
      X = perturbed(X, step);
      if (small(step, 1e-9)) break;
    }
    gauss_newton();
    c.rms_m = weighted_rms();
    c.matches = m.size();
    const double s2 = (w.array() * r.array().square()).sum() /
                      std::max<double>(1.0, static_cast<double>(m.size()) - 6.0);
    const Eigen::MatrixXd cov = s2 * H.inverse();
    for (int d = 0; d < 6; ++d) c.sigma[d] = std::sqrt(std::max(0.0, cov(d, d)));
    if (P > 6) {
      c.sigma_focal = std::sqrt(std::max(0.0, cov(6, 6)));
      c.sigma_principal = Eigen::Vector2d(std::sqrt(std::max(0.0, cov(7, 7))),
                                          std::sqrt(std::max(0.0, cov(8, 8))));
      c.sigma_radial_per_m = std::sqrt(std::max(0.0, cov(9, 9)));
    }
  }

  // The used view that disagrees most with the others (its weighted residual RMS over the
  // last matches), and the median of all used views' RMS; v.size() when there is none.
  std::size_t worst_view(double& worst_rms, double& median_rms) const {
    std::vector<double> ss(v.size(), 0.0), ws(v.size(), 0.0);
    for (std::size_t k = 0; k < m.size(); ++k)
      for (const std::size_t view : {m[k].i, m[k].j}) {
        const auto i = static_cast<Eigen::Index>(k);
        ss[view] += w[i] * r[i] * r[i];
        ws[view] += w[i];
      }
    std::vector<double> rms;
    std::size_t worst = v.size();
    worst_rms = 0.0;
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (!use[k] || ws[k] <= 0.0) continue;
      const double e = std::sqrt(ss[k] / ws[k]);
      rms.push_back(e);
      if (e > worst_rms) worst_rms = e, worst = k;
    }
    median_rms = rms.empty() ? 0.0 : median(rms);
    return worst;
  }

  std::vector<ViewData> v;
  Model X;
  const int P;  // unknowns
  std::vector<char> use;

 private:
  double weighted_rms() const {
    return std::sqrt((w.array() * r.array().square()).sum() / w.sum());
  }

  // One Gauss-Newton step on the matches m: residuals r, weights w (Huber), normal matrix H.
  Eigen::VectorXd gauss_newton() {
    const auto N = static_cast<Eigen::Index>(m.size());
    r = residuals(m, v, X);
    w.resize(N);
    for (Eigen::Index k = 0; k < N; ++k) {
      const double a = std::abs(r[k]);
      w[k] = m[static_cast<std::size_t>(k)].w * (a <= prm_.huber_m ? 1.0 : prm_.huber_m / a);
    }
    Eigen::MatrixXd J(N, P);
    for (int d = 0; d < P; ++d) {
      const double h = 1e-6;
      Eigen::VectorXd e = Eigen::VectorXd::Zero(P);
      e[d] = h;
      J.col(d) = (residuals(m, v, perturbed(X, e)) - residuals(m, v, perturbed(X, -e))) / (2 * h);
    }
    H = J.transpose() * w.asDiagonal() * J;
    // A direction the matches do not constrain (each unknown in units of what it moves a point
    // by at the stand-off, so that they compare): the views or the scene leave it open.
    Eigen::VectorXd scale(P);
    scale.head<6>() << 1.0, 1.0, 1.0, kLever, kLever, kLever;
    if (P > 6) scale.tail<4>() << kFocalLever, kLever, kLever, kRadialLever;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(scale.cwiseInverse().asDiagonal() * H *
                                                            scale.cwiseInverse().asDiagonal());
    if (!(es.eigenvalues()[0] > kMinConditioning * es.eigenvalues()[P - 1])) {
      std::ostringstream e;
      e.precision(2);
      e << "the views leave the mount undetermined along (" << es.eigenvectors().col(0).transpose()
        << ") [x y z, turn x y z" << (P > 6 ? ", focal, principal x y, distortion" : "")
        << "]: turn the scanner about more axes, or scan a scene with faces three ways";
      throw StageError(kStage, e.str());
    }
    const Eigen::VectorXd g = J.transpose() * (w.array() * r.array()).matrix();
    return -H.ldlt().solve(g);
  }

  const HandEyeParams& prm_;
  std::vector<Match> m;
  Eigen::MatrixXd H;
  Eigen::VectorXd r, w;
};

// The result refused when the views still disagree or leave the mount (or the focal length,
// when fitted) undetermined beyond the parameters' bounds.
void check_hand_eye(const HandEyeCalibration& c, const HandEyeParams& prm, int unknowns) {
  std::ostringstream e;
  e.precision(3);
  if (!(c.rms_m <= prm.max_rms_m)) {
    e << "the views disagree by " << c.rms_m * 1e3 << " mm RMS after calibration (more than "
      << prm.max_rms_m * 1e3 << " mm): the scene moved or a tracked pose is wrong";
    throw StageError(kStage, e.str());
  }
  if (!(c.sigma.head<3>().maxCoeff() <= prm.max_sigma_m) ||
      !(c.sigma.tail<3>().maxCoeff() <= prm.max_sigma_rad)) {
    e << "the views leave the mount undetermined (standard deviation "
      << c.sigma.head<3>().maxCoeff() * 1e3 << " mm, "
      << c.sigma.tail<3>().maxCoeff() * 180.0 / M_PI
      << "°): turn the scanner about more axes, or scan a scene with faces three ways";
    throw StageError(kStage, e.str());
  }
  if (unknowns > 6 && !(c.sigma_focal <= prm.max_sigma_focal)) {
    e << "the views leave the camera's focal length undetermined (standard deviation "
      << c.sigma_focal * 100.0 << " %, more than " << prm.max_sigma_focal * 100.0
      << " %): tilt the views further, or scan a scene with more depth";
    throw StageError(kStage, e.str());
  }
}
}  // namespace

HandEyeCalibration calibrate_hand_eye(const std::vector<HandEyeView>& views,
                                      const Isometry3d& initial, const HandEyeParams& prm,
                                      const DepthCorrection& initial_depth) {
  if (views.size() < 3)
    throw StageError(kStage, "needs at least 3 views, got " + std::to_string(views.size()));
  std::vector<ViewData> v(views.size());
  for (std::size_t k = 0; k < views.size(); ++k) {
    v[k].p = thin(views[k].camera_points, prm.voxel_m, prm.max_range_m, prm.angular_thinning);
    v[k].T = views[k].T_tracker_body;
    if (v[k].p.size() < 100) {
      throw StageError(kStage, "view " + std::to_string(k) + " has only " +
                                   std::to_string(v[k].p.size()) + " points within " +
                                   std::to_string(prm.max_range_m) + " m");
    }
    prepare(v[k], prm);
  }
  HandEyeCalibration c;
  HandEyeFit fit(std::move(v), Model{initial, prm.depth ? initial_depth : DepthCorrection{}}, prm);
  // A view whose tracked pose is off (markers partly hidden, a ghost taken for one) disagrees
  // with all the others: the worst is left out while it disagrees kViewOutlier times as much as
  // the median view, keeping at least two thirds of them.
  const std::size_t n = fit.v.size();
  const std::size_t keep_min = std::max<std::size_t>(3, (2 * n + 2) / 3);
  for (;;) {
    fit.solve(c);
    double worst_rms = 0.0, median_rms = 0.0;
    const std::size_t worst = fit.worst_view(worst_rms, median_rms);
    const auto used = static_cast<std::size_t>(std::count(fit.use.begin(), fit.use.end(), 1));
    if (worst == n || used <= keep_min || !(worst_rms > kViewOutlier * median_rms)) break;
    fit.use[worst] = 0;
    c.views_left_out.push_back(worst);
  }
  c.T_body_scanner = fit.X.X;
  c.depth = fit.X.c;
  check_hand_eye(c, prm, fit.P);
  return c;
}

std::vector<Isometry3d> hand_eye_targets(const Vector3d& centre, const Vector3d& up,
                                         const Vector3d& robot_position, double standoff_m,
                                         double tilt_rad, int azimuths) {
  std::vector<Isometry3d> t;
  const Vector3d u = up.normalized();
  Vector3d toward = robot_position - centre;
  toward -= toward.dot(u) * u;
  if (toward.norm() < 1e-9) toward = u.unitOrthogonal();
  toward.normalize();
  const Vector3d side = u.cross(toward);
  t.push_back(scanner_target(centre, u, robot_position, standoff_m));
  Isometry3d spun = t.back();
  spun.linear() = spun.linear() * Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitZ());
  t.push_back(spun);
  for (int k = 0; k < azimuths; ++k) {
    const double a = 2.0 * M_PI * k / azimuths;
    const Vector3d axis = std::cos(a) * side + std::sin(a) * toward;
    const Vector3d N = Eigen::AngleAxisd(tilt_rad, axis) * u;
    t.push_back(scanner_target(centre, N, robot_position, standoff_m));
  }
  return t;
}

HandEyeRun calibrate_scanner_in_place(hal::Robot& robot, hal::Tracker& tracker,
                                      hal::DepthCamera& camera, const Isometry3d& T_tracker_base,
                                      const Vector3d& centre, const ScannerCalibration& initial,
                                      const ScanParams& scan, double tilt_rad,
                                      const HandEyeParams& params,
                                      const std::function<void(const std::string&)>& progress) {
  const Isometry3d T_base_tracker = T_tracker_base.inverse();
  const Isometry3d home = robot.flange_pose();
  const Isometry3d T_flange_scanner =
      measure_flange_scanner(robot, tracker, T_tracker_base, initial);
  std::vector<Isometry3d> targets = hand_eye_targets(
      centre, T_tracker_base.linear().col(2), T_tracker_base.translation(), scan.standoff_m, tilt_rad,
      params.azimuths);
  // Each view on its own: one out of reach is left out, not the calibration. The views are
  // spread evenly around the work by design, so none is searched for elsewhere (a searched
  // view swings toward its neighbours and tilts steeper).
  std::vector<Isometry3d> flange;
  ScanParams planned_only = scan;
  planned_only.view_search = false;
  for (const Isometry3d& t : targets) {
    std::vector<Isometry3d> one{t}, f;
    try {
      reachable_scan_poses(robot, one, T_base_tracker, T_flange_scanner, planned_only, f);
    } catch (const StageError&) {
      continue;
    }
    flange.push_back(f.front());
  }
  if (flange.size() < 3) {
    throw StageError(kStage, std::to_string(targets.size() - flange.size()) + " of " +
                                 std::to_string(targets.size()) +
                                 " calibration views around the work object cannot be reached "
                                 "(at least 3 must be)");
  }
  // Of each view only what the fit reads is kept: its points in the camera frame and the body's
  // tracked pose.
  std::vector<HandEyeView> views;
  HandEyeRun run;
  for (std::size_t k = 0; k < flange.size(); ++k) {
    if (progress)
      progress("view " + std::to_string(k + 1) + " of " + std::to_string(flange.size()));
    ScannerCalibration raw = initial;  // the device's own points: the fit finds the correction
    raw.depth = DepthCorrection{};
    ScanParams view = scan;
    view.sub_poses = 1;  // a view's points in its own camera frame
    auto one = acquire_scans(robot, tracker, camera, {flange[k]}, raw, view);
    Scan& s = one.front();
    views.push_back({std::move(s.frame.points), s.T_tracker_body});
    run.body_poses.push_back(s.T_tracker_body);
  }
  hal::ToolPoseWaypoint w;
  w.pose = home;
  w.motion = hal::MotionType::Joint;
  w.joint_speed_fraction = scan.joint_speed_fraction;
  robot.move_to(w);
  if (progress) progress("fitting the mount to " + std::to_string(views.size()) + " views");
  run.result = calibrate_hand_eye(views, initial.T_body_scanner, params, initial.depth);
  return run;
}

}  // namespace tracetwin::core
