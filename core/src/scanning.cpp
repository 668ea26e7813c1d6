#include "tracetwin/core/scanning.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <sstream>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <Eigen/Eigenvalues>

#include "pcl_points.hpp"
#include "pose_yaml.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/hal/config.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Vector3d;

Isometry3d scanner_target(const Vector3d& p, const Vector3d& N_in, const Vector3d& robot,
                          double standoff) {
  const Vector3d N = N_in.normalized();
  Vector3d Rb = robot - p;  // eq. 5.1
  Rb -= Rb.dot(N) * N;
  if (Rb.norm() < 1e-6) {
    throw StageError("scan planning",
                     "the direction to the robot is parallel to the path's normal: no image "
                     "orientation toward the robot");
  }
  Rb.normalize();
  Isometry3d T = Isometry3d::Identity();  // eq. 5.2
  T.linear().col(0) = -Rb.cross(N);
  T.linear().col(1) = Rb;
  T.linear().col(2) = -N;
  T.translation() = p + standoff * N;
  return T;
}

namespace {
// The direction the views look from: the given normal, else the path's plane normal, else
// (a nearly straight path, or a curve in a steep plane) up made perpendicular to the path.
Vector3d view_normal(const Points& path, const Vector3d& up, const ScanParams& params,
                     const std::optional<Vector3d>& normal) {
  if (normal) return normal->normalized();
  const Pca pc = pca(path);
  Vector3d N;
  const Vector3d a = pc.axes.col(0);
  const double l2 = pc.variances(1), l3 = pc.variances(2);
  if (l2 < 1e-4 * pc.variances(0) ||
      l3 > 0.25 * l2) {  // no distinct third component: a (nearly) straight path
    N = up - up.dot(a) * a;
  } else {
    N = pc.axes.col(2);
    // A curve in a steep plane (a wavy edge along the top of a front face lies in that face)
    // has that plane's normal as its third component: a view along it looks at the face below
    // the edge from the side, the top beyond it at grazing. The scanner looks down on the
    // work: such a path is viewed like a straight one, from up made perpendicular to it.
    if (params.max_plane_tilt_rad < M_PI / 2 &&
        std::abs(N.dot(up)) < std::cos(params.max_plane_tilt_rad))
      N = up - up.dot(a) * a;
  }
  if (N.norm() < 1e-9) {
    throw StageError("scan planning", "the path runs along the robot's up axis: no normal");
  }
  N.normalize();
  if (N.dot(up) < 0) N = -N;
  return N;
}

// The path's arc length and its direction at each point: the chord over ± 7.5 mm of arc (the
// hand's noise averaged).
struct PathDirections {
  explicit PathDirections(const Points& path) : arc(arc_lengths(path)), dir(path.size()) {
    for (std::size_t j = 0, a = 0, b = 0; j < path.size(); ++j) {
      dir[j].setZero();
      while (arc[j] - arc[a] > 7.5e-3) ++a;
      while (b + 1 < path.size() && arc[b + 1] - arc[j] <= 7.5e-3) ++b;
      const std::size_t lo = a == j && j > 0 ? j - 1 : a;  // sparse points: the neighbours
      const std::size_t hi = b == j && j + 1 < path.size() ? j + 1 : b;
      if ((path[hi] - path[lo]).norm() > 1e-9) dir[j] = (path[hi] - path[lo]).normalized();
    }
  }
  std::size_t index_at(double s_m) const {  // the first point at or beyond arc length s
    return static_cast<std::size_t>(std::lower_bound(arc.begin(), arc.end(), s_m) - arc.begin());
  }
  Vector3d mean_dir(std::size_t from, std::size_t to) const {  // over [from, to]
    Vector3d m = Vector3d::Zero();
    for (std::size_t j = from; j <= to && j < dir.size(); ++j) m += dir[j];
    return m.norm() > 1e-9 ? Vector3d(m.normalized()) : m;
  }
  static double angle(const Vector3d& u, const Vector3d& v) {
    return std::acos(std::clamp(u.dot(v), -1.0, 1.0));
  }
  // How far a stretch turns: its first quarter's mean direction against its last quarter's.
  double turn_of(std::size_t first, std::size_t last) const {
    const double q = 0.25 * (arc[last] - arc[first]);
    const Vector3d u = mean_dir(first, std::max(first, index_at(arc[first] + q)));
    const Vector3d v = mean_dir(std::min(last, index_at(arc[last] - q)), last);
    return u.norm() > 0.5 && v.norm() > 0.5 ? angle(u, v) : 0.0;
  }
  std::vector<double> arc;
  std::vector<Vector3d> dir;
};

// Stretches of at most max_span of arc length, each cut again while its direction turns by
// more than max_turn (a side view tilted about the stretch's direction sees the face beyond
// the edge at its ends turned by half the turn: sight sin tilt · cos(turn / 2)): at a corner
// where the path turns sharply, else at its middle (an arc). First and last point, inclusive.
std::vector<std::pair<std::size_t, std::size_t>> view_stretches(const Points& path,
                                                                const ScanParams& params) {
  const PathDirections pd(path);
  const std::vector<double>& arc = pd.arc;
  const double length = polyline_length(path);
  constexpr double kCornerWindow = 10e-3;  // the turn at a point: directions ± this apart
  constexpr double kMinStretch = 2.0 * kCornerWindow;
  constexpr std::size_t kMaxStretches = 16;
  std::vector<std::pair<std::size_t, std::size_t>> stretches;
  const int n = std::max(1, static_cast<int>(std::ceil(length / params.max_span_m - 1e-9)));
  std::size_t begin = 0;
  for (int k = 1; k <= n; ++k) {
    std::size_t end = k == n ? path.size() - 1 : pd.index_at(length * k / n);
    end = std::clamp(end, begin, path.size() - 1);
    stretches.emplace_back(begin, end);
    begin = std::min(end + 1, path.size() - 1);
    if (end + 1 >= path.size()) break;
  }
  for (std::size_t k = 0; params.max_turn_rad < M_PI && k < stretches.size();) {
    const auto [first, last] = stretches[k];
    if (stretches.size() >= kMaxStretches || arc[last] - arc[first] < 2.0 * kMinStretch ||
        pd.turn_of(first, last) <= params.max_turn_rad) {
      ++k;
      continue;
    }
    // The sharpest turn at least kMinStretch from either end; a corner when it turns by more
    // than half of max_turn within ± kCornerWindow, else (an arc) the stretch's middle.
    std::size_t sharpest_at = 0;
    double sharpest = 0.0;
    for (std::size_t j = pd.index_at(arc[first] + kMinStretch);
         j < path.size() && j <= last && arc[j] <= arc[last] - kMinStretch; ++j) {
      const Vector3d u = pd.dir[std::max(first, pd.index_at(arc[j] - kCornerWindow))];
      const Vector3d v = pd.dir[std::min(last, pd.index_at(arc[j] + kCornerWindow))];
      if (u.norm() < 0.5 || v.norm() < 0.5) continue;
      if (const double t = PathDirections::angle(u, v); t > sharpest) sharpest = t, sharpest_at = j;
    }
    const std::size_t cut = std::clamp(sharpest > 0.5 * params.max_turn_rad
                                           ? sharpest_at
                                           : pd.index_at(0.5 * (arc[first] + arc[last])),
                                       first + 1, last - 1);
    stretches[k] = {first, cut};
    stretches.insert(stretches.begin() + static_cast<std::ptrdiff_t>(k) + 1, {cut + 1, last});
  }
  return stretches;
}
}  // namespace

std::vector<Isometry3d> plan_scans(const Points& path, const Vector3d& robot, const Vector3d& up,
                                   const ScanParams& params,
                                   const std::optional<Vector3d>& normal) {
  if (path.size() < 2) throw StageError("scan planning", "the path has fewer than 2 points");
  const Vector3d N = view_normal(path, up, params, normal);
  std::vector<Isometry3d> out;
  for (const auto& [first, last] : view_stretches(path, params)) {
    Vector3d sum = Vector3d::Zero();
    for (std::size_t j = first; j <= last; ++j) sum += path[j];
    const Vector3d centre = sum / static_cast<double>(last - first + 1);
    if (params.side_tilt_rad <= 0.0 || last <= first) {
      out.push_back(scanner_target(centre, N, robot, params.standoff_m));
      continue;
    }
    Vector3d d = pca(path, first, last + 1).axes.col(0);
    d = (d - d.dot(N) * N).normalized();
    for (double sign : {1.0, -1.0}) {
      const Vector3d Nk = Eigen::AngleAxisd(sign * params.side_tilt_rad, d) * N;
      out.push_back(scanner_target(centre, Nk, robot, params.standoff_m));
    }
  }
  return out;
}

std::vector<Isometry3d> plan_added_views(const Points& path,
                                         const std::vector<std::pair<double, double>>& stretches,
                                         const Points& surface, const Vector3d& robot,
                                         const Vector3d& up, const ScanParams& params) {
  std::vector<std::pair<double, double>> order = stretches;
  std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) {
    return a.second - a.first > b.second - b.first;
  });
  const std::vector<double> arc = arc_lengths(path);
  // The face beside the path: surface points within this of the stretch's middle, across it.
  constexpr double kNear = 15e-3;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  if (!surface.empty()) tree.setInputCloud(detail::to_pcl(surface));
  std::vector<Isometry3d> out;
  for (const auto& [from, to] : order) {
    if (out.size() >= static_cast<std::size_t>(params.max_added_views)) break;
    const auto first = static_cast<std::size_t>(
        std::lower_bound(arc.begin(), arc.end(), from - 1e-9) - arc.begin());
    auto last = static_cast<std::size_t>(
        std::upper_bound(arc.begin(), arc.end(), to + 1e-9) - arc.begin());
    if (last > 0) --last;
    if (first >= path.size() || last <= first) continue;
    const std::size_t mid = static_cast<std::size_t>(
        std::lower_bound(arc.begin(), arc.end(), 0.5 * (from + to)) - arc.begin());
    const Vector3d centre = path[std::min(mid, path.size() - 1)];
    Vector3d d = path[last] - path[first];
    Vector3d N = up - up.dot(d.normalized()) * d.normalized();
    if (d.norm() < 1e-9 || N.norm() < 1e-9) continue;
    d.normalize();
    N.normalize();
    const Vector3d across = d.cross(N);  // the side a +side_tilt turn about d moves the camera to
    // Which side the scanned face lies on: the mean offset across the path of the surface points
    // near the middle (the face beside the path); the view looks from the other side.
    double offset = 0.0;
    int count = 0;
    if (!surface.empty()) {
      std::vector<int> idx;
      std::vector<float> d2;
      tree.radiusSearch(detail::to_pcl_point(centre), kNear, idx, d2);
      for (const int i : idx) {
        const double o = (surface[static_cast<std::size_t>(i)] - centre).dot(across);
        if (std::abs(o) > 0.25 * kNear) offset += o > 0 ? 1.0 : -1.0, ++count;
      }
    }
    std::vector<double> signs{1.0, -1.0};
    if (count > 0 && std::abs(offset) > 0.5 * count) signs = {offset > 0 ? -1.0 : 1.0};
    for (const double sign : signs) {
      if (out.size() >= static_cast<std::size_t>(params.max_added_views)) break;
      const Vector3d Nk = Eigen::AngleAxisd(sign * params.side_tilt_rad, d) * N;
      out.push_back(scanner_target(centre, Nk, robot, params.standoff_m));
    }
  }
  return out;
}

Isometry3d scan_flange_target(const Isometry3d& T_base_tracker, const Isometry3d& T_tracker_scanner,
                              const Isometry3d& T_flange_scanner) {
  return T_base_tracker * T_tracker_scanner * T_flange_scanner.inverse();  // eq. 5.3
}

Isometry3d measure_flange_scanner(hal::Robot& robot, hal::Tracker& tracker,
                                  const Isometry3d& T_tracker_base, const ScannerCalibration& cal) {
  const hal::RigidBodySample s = tracker.measure(cal.body, 0.2);
  if (!s.valid) {
    throw StageError("scan", "the tracker does not see the scanner's body '" + cal.body + "'");
  }
  return (T_tracker_base * robot.flange_pose()).inverse() * s.pose * cal.T_body_scanner;
}

namespace {

/// One view of the search: the view axis's tilt from up and the swing of its direction about
/// up (from the planned one), the stand-off, and how well it sees the face beside the path.
struct ViewCandidate {
  double tilt = 0.0, swing = 0.0, standoff = 0.0, side_view = 1.0, quality = 1.0;
};

/// The views the search tries after the planned one, best first (see ScanParams::view_search).
std::vector<ViewCandidate> search_candidates(double planned_tilt, const ScanParams& params) {
  const double deg = M_PI / 180.0;
  std::vector<double> tilts{planned_tilt}, swings{0.0};
  if (planned_tilt > 1e-3) {
    // A side view: steeper, its direction swung about up. The camera's offset beyond the path
    // is standoff · sin tilt · cos swing, which is also how directly it sees the face beside
    // the path; a steeper tilt swung farther keeps that sight with the camera moved aside and
    // lower, which an arm at the end of its reach may still get to. (A shallower tilt sees the
    // face less directly than the planned view.)
    tilts = {planned_tilt, planned_tilt + 10 * deg, planned_tilt + 20 * deg, planned_tilt + 30 * deg};
    swings = {0.0, 20 * deg, -20 * deg, 40 * deg, -40 * deg, 60 * deg, -60 * deg};
  }
  std::vector<double> standoffs{params.standoff_m};
  for (const double d : {0.05, 0.10, -0.05, 0.15})
    if (params.standoff_m + d >= params.min_standoff_m - 1e-9 &&
        params.standoff_m + d <= params.max_standoff_m + 1e-9)
      standoffs.push_back(params.standoff_m + d);
  std::vector<ViewCandidate> out;
  for (const double t : tilts)
    for (const double w : swings)
      for (const double s : standoffs) {
        ViewCandidate c{t, w, s};
        // The face beside the path is seen along sin(tilt)·cos(swing) of the view axis. Beyond
        // max_face_incidence (or the planned view's own incidence, if that is larger), it
        // returns too few and too noisy points to fit a corner to.
        const double sight = std::sin(t) * std::cos(w);
        if (planned_tilt > 1e-3 &&
            sight < std::min(std::cos(params.max_face_incidence_rad), std::sin(planned_tilt)) - 1e-9)
          continue;
        c.side_view = planned_tilt > 1e-3 ? sight / std::sin(planned_tilt) : 1.0;
        // Tilted beyond max_face_incidence, the face the path runs on is the grazing one.
        if (t > params.max_face_incidence_rad + 1e-9 && t > planned_tilt) continue;
        // The Kinect's axial noise grows with the square of the range (REFERENCE.md section 2);
        // a shorter stand-off than planned is no better (nearer the device's minimum range).
        c.quality = std::min(c.side_view, 1.0) * std::min(1.0, std::pow(params.standoff_m / s, 2));
        out.push_back(c);
      }
  std::stable_sort(out.begin(), out.end(), [&](const ViewCandidate& a, const ViewCandidate& b) {
    if (std::abs(a.quality - b.quality) > 1e-9) return a.quality > b.quality;
    // Equal sight: the view nearest the planned one (10° of turn counted like 50 mm).
    auto off = [&](const ViewCandidate& c) {
      return std::abs(c.tilt - planned_tilt) + std::abs(c.swing) +
             std::abs(c.standoff - params.standoff_m) * (10.0 * M_PI / 180.0) / 0.05;
    };
    return off(a) < off(b);
  });
  return out;
}

/// The same flange pose with the wrist's other solution: (R, B, T) → (R + π, −B, T + π), each
/// wrapped into its range; empty when the robot has no joints named R, B and T.
std::optional<Eigen::VectorXd> flipped_wrist(const hal::Robot& robot, const Eigen::VectorXd& q) {
  const std::vector<std::string> names = robot.joint_names();
  auto index = [&](const char* n) {
    const auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  const int r = index("R"), b = index("B"), t = index("T");
  if (r < 0 || b < 0 || t < 0 || q.size() != static_cast<Eigen::Index>(names.size())) return {};
  const Eigen::VectorXd lo = robot.lower_limits_rad(), hi = robot.upper_limits_rad();
  Eigen::VectorXd f = q;
  f[b] = -q[b];
  for (const int k : {r, t}) {
    f[k] = q[k] + M_PI;
    while (f[k] > hi[k]) f[k] -= 2.0 * M_PI;
    while (f[k] < lo[k]) f[k] += 2.0 * M_PI;
  }
  return f;
}

/// The nearest joint's distance from its limit; joints that span a full turn do not count.
double joint_margin(const hal::Robot& robot, const Eigen::VectorXd& q) {
  const Eigen::VectorXd lo = robot.lower_limits_rad(), hi = robot.upper_limits_rad();
  double m = std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < q.size() && k < lo.size(); ++k)
    if (hi[k] - lo[k] < 2.0 * M_PI - 1e-3) m = std::min({m, q[k] - lo[k], hi[k] - q[k]});
  return m;
}

/// The search's second pass: its best candidates, each from kRestartSeeds seeds.
constexpr std::size_t kRestartCandidates = 12;
constexpr int kRestartSeeds = 8;

}  // namespace

std::vector<Eigen::VectorXd> spread_joint_seeds(const Eigen::VectorXd& lower,
                                                const Eigen::VectorXd& upper, int count) {
  constexpr std::array<int, 8> kPrimes{2, 3, 5, 7, 11, 13, 17, 19};
  std::vector<Eigen::VectorXd> out;
  for (int r = 1; r <= count; ++r) {
    Eigen::VectorXd q(lower.size());
    for (Eigen::Index j = 0; j < lower.size(); ++j) {
      const double u = std::fmod(0.5 + r * std::sqrt(static_cast<double>(kPrimes[j % 8])), 1.0);
      q[j] = lower[j] + (0.1 + 0.8 * u) * (upper[j] - lower[j]);
    }
    out.push_back(q);
  }
  return out;
}

namespace {
// The search for one reachable scanner pose per planned view, from the last reached pose's
// joints: the planned view turned about its axis, then views near it that see the face beside
// the path as well or nearly so, then the planned view tilted back toward up.
class ViewSearch {
 public:
  ViewSearch(const hal::Robot& robot, const Isometry3d& T_base_tracker,
             const Isometry3d& T_flange_scanner, const ScanParams& params)
      : robot_(robot),
        T_base_tracker_(T_base_tracker),
        T_flange_scanner_(T_flange_scanner),
        params_(params),
        up_(T_base_tracker.linear().transpose().col(2)) {  // base z in the tracker
    for (const Eigen::VectorXd& q :
         spread_joint_seeds(robot.lower_limits_rad(), robot.upper_limits_rad(), kRestartSeeds))
      restart_seeds_.emplace_back(q);
  }

  // The view for `planned`; throws StageError naming view k when none is reached.
  void reach(std::size_t k, const Isometry3d& planned, ScanView& view, Isometry3d& T,
             Isometry3d& F) {
    planned_ = planned;
    p_ = planned * Vector3d(0, 0, params_.standoff_m);  // the path point on the axis
    a0_ = -planned.linear().col(2);                     // from the path toward the scanner
    planned_tilt_ = tilt_of(planned);
    tried_ = 0;
    planned_error_.clear();
    if (!turned() && !(params_.view_search && searched()) && !tilted_back()) {
      throw StageError("scan planning", "scan pose " + std::to_string(k) +
                                            " cannot be reached, turned, moved or tilted back");
    }
    chosen_.planned_error = planned_error_;
    chosen_.candidates = tried_;
    seed_ = chosen_q_;
    view = chosen_;
    T = chosen_T_;
    F = chosen_F_;
  }

 private:
  enum class Seeds { last, with_flip, restarts };
  static constexpr std::array<double, 4> kTurns{0.0, 180.0, 90.0, 270.0};
  static constexpr std::array<double, 8> kAllTurns{0.0,  180.0, 90.0,  270.0,
                                                   45.0, 225.0, 135.0, 315.0};

  double tilt_of(const Isometry3d& X) const {
    return std::acos(std::clamp(-X.linear().col(2).dot(up_), -1.0, 1.0));
  }

  // One view: the planned orientation turned to `a` (the shortest turn), spun about the optical
  // axis, at stand-off `standoff`, its IK from the last pose's joints (and the wrist's other
  // solution of the first try, or the restart seeds). True when reached.
  bool try_view(const Vector3d& a, double spin_deg, double standoff, double side_view, double swing,
                Seeds from) {
    Isometry3d T = planned_;
    T.linear() = Eigen::Quaterniond::FromTwoVectors(a0_, a).toRotationMatrix() * planned_.linear();
    T.linear() = T.linear() * Eigen::AngleAxisd(spin_deg * M_PI / 180.0, Vector3d::UnitZ());
    T.translation() = p_ - standoff * T.linear().col(2);
    const Isometry3d F = scan_flange_target(T_base_tracker_, T, T_flange_scanner_);
    std::vector<std::optional<Eigen::VectorXd>> seeds{seed_};
    if (from == Seeds::restarts)
      seeds.insert(seeds.end(), restart_seeds_.begin(), restart_seeds_.end());
    for (std::size_t s = 0; s < seeds.size(); ++s) {
      ++tried_;
      const hal::IkResult ik = robot_.inverse_kinematics(F, seeds[s]);
      if (!ik.ok && planned_error_.empty() && tried_ == 1) planned_error_ = ik.error;
      if (from == Seeds::with_flip && s == 0)
        if (auto f = flipped_wrist(robot_, ik.position_rad)) seeds.push_back(f);
      if (!ik.ok) continue;
      chosen_ = {planned_tilt_,
                 tilt_of(T),
                 spin_deg * M_PI / 180.0,
                 planned_error_,
                 standoff,
                 side_view,
                 swing,
                 joint_margin(robot_, ik.position_rad)};
      chosen_T_ = T;
      chosen_F_ = F;
      chosen_q_ = ik.position_rad;
      return true;
    }
    return false;
  }

  // The planned view, turned about its axis.
  bool turned() {
    for (const double spin : kTurns)
      if (try_view(a0_, spin, params_.standoff_m, 1.0, 0.0, Seeds::last)) return true;
    return false;
  }

  // Views near it that see the face beside the path as well or nearly so; when none is
  // reached from the last pose's joints (or the wrist's other solution), the best of them
  // again from joints spread over the arm's range (the solver is local: it stalls on the way
  // to an arm configuration far from its seed).
  bool searched() {
    const Vector3d side = (a0_ - a0_.dot(up_) * up_).norm() > 1e-9
                              ? Vector3d((a0_ - a0_.dot(up_) * up_).normalized())
                              : Vector3d(up_.unitOrthogonal());
    const std::vector<ViewCandidate> candidates = search_candidates(planned_tilt_, params_);
    for (const bool again : {false, true}) {
      for (std::size_t i = 0; i < candidates.size(); ++i) {
        if (again && i >= kRestartCandidates) break;
        const ViewCandidate& c = candidates[i];
        const Vector3d dir = Eigen::AngleAxisd(c.swing, up_) * side;
        const Vector3d a = std::cos(c.tilt) * up_ + std::sin(c.tilt) * dir;
        const std::vector<double> spins =
            again ? std::vector<double>(kTurns.begin(), kTurns.end())
                  : std::vector<double>(kAllTurns.begin(), kAllTurns.end());
        for (const double spin : spins)
          if (try_view(a, spin, c.standoff, c.side_view, c.swing,
                       again ? Seeds::restarts : Seeds::with_flip))
            return true;
      }
    }
    return false;
  }

  // Tilted halfway, then fully back toward up: less (or none) of the face beside the path.
  bool tilted_back() {
    const Vector3d axis = a0_.cross(up_);
    for (const double tilt_scale : {0.5, 0.0}) {
      const Vector3d a =
          axis.norm() > 1e-9
              ? Vector3d(Eigen::AngleAxisd((1.0 - tilt_scale) * planned_tilt_, axis.normalized()) *
                         a0_)
              : a0_;
      const double side_view = planned_tilt_ > 1e-3 ? tilt_scale : 1.0;
      for (const double spin : kTurns)
        if (try_view(a, spin, params_.standoff_m, side_view, 0.0, Seeds::last)) return true;
    }
    return false;
  }

  const hal::Robot& robot_;
  const Isometry3d T_base_tracker_, T_flange_scanner_;
  const ScanParams& params_;
  const Vector3d up_;
  std::vector<std::optional<Eigen::VectorXd>> restart_seeds_;
  std::optional<Eigen::VectorXd> seed_;  // the last reached pose's joints
  // The view being searched, and the one reached.
  Isometry3d planned_;
  Vector3d p_, a0_;
  double planned_tilt_ = 0.0;
  int tried_ = 0;
  std::string planned_error_;
  ScanView chosen_;
  Isometry3d chosen_T_, chosen_F_;
  Eigen::VectorXd chosen_q_;
};
}  // namespace

void reachable_scan_poses(const hal::Robot& robot, std::vector<Isometry3d>& targets,
                          const Isometry3d& T_base_tracker, const Isometry3d& T_flange_scanner,
                          const ScanParams& params, std::vector<Isometry3d>& flange,
                          std::vector<ScanView>* views) {
  flange.clear();
  if (views) views->clear();
  ViewSearch search(robot, T_base_tracker, T_flange_scanner, params);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    ScanView view;
    Isometry3d T, F;
    search.reach(k, targets[k], view, T, F);
    if (views) views->push_back(view);
    targets[k] = T;
    flange.push_back(F);
  }
}

hal::DepthFrame capture_averaged(hal::DepthCamera& camera, int frames, std::size_t pose) {
  if (frames <= 1) return camera.capture();
  // Per-pixel mean over the frames' depths (the points are derived once, from the mean); a pixel
  // counts when valid in at least half of them.
  hal::DepthFrame out;
  std::size_t N = 0;
  std::vector<double> sum;
  std::vector<int> count;
  bool first = true;
  camera.capture_depths(frames, [&](const hal::DepthFrame& f) {
    if (first) {
      out = f;
      N = out.pixel_count();
      sum.assign(N, 0.0);
      count.assign(N, 0);
      first = false;
    }
    if (f.pixel_count() != N)
      throw StageError("scan", "depth frames of different sizes at scan pose " + std::to_string(pose));
    for (std::size_t i = 0; i < N; ++i)
      if (f.valid[i]) sum[i] += f.depth_m[i], ++count[i];
  });
  const int need = (frames + 1) / 2;
  for (std::size_t i = 0; i < N; ++i) {
    const bool ok = count[i] >= need;
    out.valid[i] = ok ? 1 : 0;
    out.depth_m[i] = ok ? static_cast<float>(sum[i] / count[i]) : 0.0f;
  }
  out.raw.clear();  // no longer the device's raw values
  out.derive_from_depth_m();
  return out;
}

double sub_pose_offset_m(int j, int k, double spread_m) {
  return k <= 1 ? 0.0 : spread_m * (2.0 * j / (k - 1) - 1.0);
}

std::vector<Scan> acquire_scans(hal::Robot& robot, hal::Tracker& tracker, hal::DepthCamera& camera,
                                const std::vector<Isometry3d>& targets,
                                const ScannerCalibration& cal, const ScanParams& params) {
  if (targets.empty()) throw StageError("scan", "no scan poses");
  std::vector<Scan> scans;
  const int K = std::max(1, params.sub_poses);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    Scan scan;
    for (int j = 0; j < K; ++j) {
      hal::ToolPoseWaypoint w;
      w.pose = targets[k] *
               Eigen::Translation3d(sub_pose_offset_m(j, K, params.sub_pose_spread_m), 0.0, 0.0);
      w.motion = hal::MotionType::Joint;
      w.joint_speed_fraction = params.joint_speed_fraction;
      robot.move_to(w);
      if (params.settle_s > 0.0) tracker.measure(cal.body, params.settle_s);  // lets time pass
      const hal::RigidBodySample s = tracker.measure(cal.body, params.measure_s);
      if (!s.valid) {
        throw StageError("scan", "the tracker does not see the scanner's body '" + cal.body +
                                     "' at scan pose " + std::to_string(k));
      }
      hal::DepthFrame frame = capture_averaged(camera, std::max(1, params.frames_per_scan / K), k);
      if (frame.points.empty()) {
        throw StageError("scan", "the depth frame at scan pose " + std::to_string(k) +
                                     " has no valid pixel (nothing within the camera's range)");
      }
      cal.depth.apply(frame.points);  // the camera's calibrated intrinsics and distortion
      const Isometry3d T_tracker_scanner = s.pose * cal.T_body_scanner;  // eq. 5.5
      if (j == 0) {
        scan.T_tracker_body = s.pose;
        scan.body_marker_error_m = s.mean_marker_error_m;
        scan.body_markers = s.markers_used;
        scan.T_tracker_scanner = T_tracker_scanner;
      } else {
        scan.body_marker_error_m = std::max(scan.body_marker_error_m, s.mean_marker_error_m);
        scan.body_markers = std::min(scan.body_markers, s.markers_used);
      }
      scan.points.reserve(scan.points.size() + frame.points.size());
      for (const auto& p : frame.points) scan.points.push_back(T_tracker_scanner * p);
      if (j == 0) scan.frame = std::move(frame);
    }
    scans.push_back(std::move(scan));
  }
  return scans;
}

namespace {
Points every_nth(const Points& p, std::size_t target) {
  const std::size_t step = std::max<std::size_t>(1, p.size() / std::max<std::size_t>(1, target));
  Points out;
  for (std::size_t i = 0; i < p.size(); i += step) out.push_back(p[i]);
  return out;
}
using detail::to_pcl;
pcl::PointXYZ pt(const Vector3d& x) {
  return detail::to_pcl_point(x);
}
}  // namespace

namespace {
// The median of the scans' body marker errors (0 for none).
double median_marker_error(const std::vector<Scan>& scans) {
  std::vector<double> e;
  for (const Scan& s : scans) e.push_back(s.body_marker_error_m);
  if (e.empty()) return 0.0;
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2];
}
}  // namespace

bool poorly_tracked(const std::vector<Scan>& scans, const Scan& scan, double ratio) {
  if (!(ratio > 0.0) || scans.size() + 1 < 3) return false;
  std::vector<Scan> all;
  for (const Scan& s : scans) {
    all.emplace_back();
    all.back().body_marker_error_m = s.body_marker_error_m;
  }
  all.emplace_back();
  all.back().body_marker_error_m = scan.body_marker_error_m;
  const double median = median_marker_error(all);
  return median > 0.0 && scan.body_marker_error_m > ratio * median;
}

std::vector<std::size_t> leave_out_poorly_tracked(std::vector<Scan>& scans, double ratio) {
  std::vector<std::size_t> out;
  if (!(ratio > 0.0) || scans.size() < 3) return out;
  const double median = median_marker_error(scans);
  if (!(median > 0.0)) return out;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    Scan& s = scans[k];
    if (!s.left_out.empty() || s.body_marker_error_m <= ratio * median) continue;
    std::ostringstream m;
    m.precision(3);
    m << "the tracker fitted the scanner's body there with " << s.body_marker_error_m * 1e3
      << " mm mean marker error, " << s.body_marker_error_m / median
      << " times the views' median (scan.max_marker_error_ratio " << ratio
      << "): a marker half hidden or merged, the pose not trusted";
    s.left_out = m.str();
    out.push_back(k);
  }
  return out;
}

Points merge_scans(std::vector<Scan>& scans, const ScanParams& params,
                   const Eigen::AlignedBox3d* keep) {
  std::size_t first = 0;
  while (first < scans.size() && !scans[first].left_out.empty()) ++first;
  if (first == scans.size()) throw StageError("scan", "no scans to merge");
  if (params.merge_icp && scans.size() > 1) {
    const Points reference = every_nth(scans[first].points, 20000);
    for (std::size_t k = first + 1; k < scans.size(); ++k) {
      if (!scans[k].left_out.empty()) continue;
      const Points moving = every_nth(scans[k].points, 3000);
      RegistrationParams rp;
      rp.max_pair_distance_m = params.merge_max_pair_m;
      rp.rotation_gain = 1.0;    // surfaces fix a turn: the lower RMS wins
      rp.turned_starts = false;  // from the tracked pose only (7 starts took 3.2 s)
      rp.convergence_m = 1e-6;   // a micrometre: 60 iterations took 0.7 s more
      // Overlap: moving points with a reference point within the pair limit.
      pcl::KdTreeFLANN<pcl::PointXYZ> tree;
      tree.setInputCloud(to_pcl(reference));
      std::vector<int> idx(1);
      std::vector<float> d2(1);
      Points overlap;
      for (const auto& x : moving)
        if (tree.nearestKSearch(pt(x), 1, idx, d2) == 1 &&
            d2[0] <= rp.max_pair_distance_m * rp.max_pair_distance_m)
          overlap.push_back(x);
      if (overlap.size() < 100) continue;
      const PathRegistration r = register_path(overlap, reference, rp);
      scans[k].merge_tracked_rms_m = nearest_distances(overlap, reference).first;
      scans[k].merge_rms_m = r.rms_m;
      double move2 = 0.0;
      for (const auto& x : overlap) move2 += (r.T * x - x).squaredNorm();
      scans[k].merge_move_m = std::sqrt(move2 / static_cast<double>(overlap.size()));
      if (!(r.rms_m < params.merge_gain * scans[k].merge_tracked_rms_m) ||
          scans[k].merge_move_m > params.merge_max_move_m)
        continue;
      scans[k].merge = r.T;
      scans[k].merge_applied = true;
      for (auto& p : scans[k].points) p = r.T * p;
    }
  }
  Points all;
  if (!keep) {
    std::size_t total = 0;
    for (std::size_t k = first; k < scans.size(); ++k)
      if (scans[k].left_out.empty()) total += scans[k].points.size();
    all.reserve(total);  // one allocation for the merged cloud
  }
  for (std::size_t k = first; k < scans.size(); ++k) {
    if (!scans[k].left_out.empty()) continue;
    if (!keep) {
      all.insert(all.end(), scans[k].points.begin(), scans[k].points.end());
      continue;
    }
    for (const auto& p : scans[k].points)
      if (keep->contains(p)) all.push_back(p);
  }
  return all;
}

std::string scanner_calibration_yaml(const ScannerCalibration& c) {
  std::ostringstream s;
  s.precision(12);
  s << "# Scanner calibration (tracetwin calibrate scanner, hand-eye): the Kinect's optical\n"
       "# frame (x right, y down, z forward) in the tracked body's frame\n"
    << "body: " << c.body << "\n";
  detail::write_pose(s, "body_scanner", c.T_body_scanner);
  s << "# the camera's own error: true focal length / reported − 1, and its depth distortion\n"
       "# (a point at depth z and image radius rho = |(x, y)| / z lies at z - radial * rho^2 * z^2)\n"
    << "depth:\n  focal_scale: " << c.depth.focal_scale << "\n  principal: ["
    << c.depth.principal.x() << ", " << c.depth.principal.y()
    << "]  # the principal point's offset / focal length\n  radial_per_m: "
    << c.depth.radial_per_m << "\n";
  return s.str();
}

ScannerCalibration read_scanner_calibration(hal::ConfigSection root) {
  ScannerCalibration c;
  c.body = root.text("body", "scanner");
  if (!root.has("body_scanner")) root.error("body_scanner", "is required");
  c.T_body_scanner = detail::read_pose(root.section("body_scanner"));
  auto depth = root.section("depth");  // absent: the device's own intrinsics, no distortion
  c.depth.focal_scale = depth.number("focal_scale", 0.0, -0.2, 0.2);
  c.depth.radial_per_m = depth.number("radial_per_m", 0.0, -1.0, 1.0);
  // the principal point's offset / focal length
  c.depth.principal = depth.vector2("principal", Eigen::Vector2d::Zero(), 0.1);
  depth.finish();
  root.finish();
  return c;
}

ScannerCalibration read_scanner_calibration(const std::string& file) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  const ScannerCalibration c = read_scanner_calibration(hal::ConfigSection::load_file(file, d));
  d->throw_if_any();
  return c;
}

}  // namespace tracetwin::core
