#include "tracetwin/core/execution.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <sstream>

#include <Eigen/Dense>

#include "pose_yaml.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/rigid_fit.hpp"
#include "tracetwin/hal/rotation.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

Isometry3d flange_target(const ExecutionFrames& f, const Isometry3d& T_tracker_tcp) {
  return f.T_base_tracker * f.T_calib * f.T_tracker_work_now * f.T_tracker_work_teach.inverse() *
         T_tracker_tcp * f.T_tcp1_tcp0 * f.T_flange_tcp.inverse();
}

std::vector<Isometry3d> flange_targets(const ExecutionFrames& f,
                                       const std::vector<Isometry3d>& targets) {
  std::vector<Isometry3d> out;
  out.reserve(targets.size());
  for (const auto& t : targets) out.push_back(flange_target(f, t));
  return out;
}

namespace {
Vector3d log_so3(const Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}
Matrix3d exp_so3(const Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}
Isometry3d perturb(const Isometry3d& T, const Eigen::Matrix<double, 6, 1>& d) {
  Isometry3d out = T;
  out.translation() += d.head<3>();
  out.linear() = exp_so3(d.tail<3>()) * T.linear();
  return out;
}
// Residual of one pose: position error and rotation vector of B⁻¹·Y·A·X (rotation weighted so
// that 1 mrad counts as 0.1 mm: a 100 mm lever).
Eigen::Matrix<double, 6, 1> pose_residual(const Isometry3d& Y, const Isometry3d& A,
                                          const Isometry3d& X, const Isometry3d& B) {
  const Isometry3d P = Y * A * X;
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = P.translation() - B.translation();
  r.tail<3>() = 0.1 * log_so3(P.linear() * B.linear().transpose());
  return r;
}
}  // namespace

namespace {
// The closed-form start: X from the relative motions' rotations (A_i⁻¹A_j) X = X (B_i⁻¹B_j)
// and then its translation by least squares; Y from every pose, averaged.
void closed_form_ax_yb(const std::vector<Isometry3d>& A, const std::vector<Isometry3d>& B,
                       Isometry3d& X, Isometry3d& Y) {
  const std::size_t n = A.size();
  // Hand–eye on relative motions: (A_i⁻¹A_j) X = X (B_i⁻¹B_j).
  std::vector<Vector3d> alpha, beta;
  std::vector<Isometry3d> Ar, Br;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const Isometry3d a = A[i].inverse() * A[j], b = B[i].inverse() * B[j];
      const Vector3d va = log_so3(a.linear()), vb = log_so3(b.linear());
      if (va.norm() < 5.0 * M_PI / 180.0) continue;  // too little rotation to constrain X
      alpha.push_back(va);
      beta.push_back(vb);
      Ar.push_back(a);
      Br.push_back(b);
    }
  }
  if (alpha.size() < 2) {
    throw StageError("robot calibration",
                     "the poses rotate too little relative to each other "
                     "(need pairs turning by more than 5°)");
  }
  Matrix3d H = Matrix3d::Zero();
  for (std::size_t k = 0; k < alpha.size(); ++k) H += beta[k] * alpha[k].transpose();
  Eigen::JacobiSVD<Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d D = Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Matrix3d RX = svd.matrixV() * D * svd.matrixU().transpose();
  Eigen::MatrixXd M(3 * static_cast<Eigen::Index>(Ar.size()), 3);
  Eigen::VectorXd v(3 * static_cast<Eigen::Index>(Ar.size()));
  for (std::size_t k = 0; k < Ar.size(); ++k) {
    const auto r = static_cast<Eigen::Index>(3 * k);
    M.block<3, 3>(r, 0) = Ar[k].linear() - Matrix3d::Identity();
    v.segment<3>(r) = RX * Br[k].translation() - Ar[k].translation();
  }
  X = Isometry3d::Identity();
  X.linear() = RX;
  X.translation() = M.colPivHouseholderQr().solve(v);
  // Y from every pose, averaged.
  Matrix3d Rsum = Matrix3d::Zero();
  Vector3d tsum = Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Isometry3d Yi = B[i] * X.inverse() * A[i].inverse();
    Rsum += Yi.linear();
    tsum += Yi.translation();
  }
  Eigen::JacobiSVD<Matrix3d> ys(Rsum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d Dy = Matrix3d::Identity();
  Dy(2, 2) = (ys.matrixU() * ys.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  Y = Isometry3d::Identity();
  Y.linear() = ys.matrixU() * Dy * ys.matrixV().transpose();
  Y.translation() = tsum / static_cast<double>(n);
}

// Gauss–Newton (Levenberg–Marquardt damped) on all poses, 12 parameters: Y A_i X = B_i.
void refine_ax_yb(const std::vector<Isometry3d>& A, const std::vector<Isometry3d>& B, Isometry3d& X,
                  Isometry3d& Y) {
  const std::size_t n = A.size();
  auto total = [&](const Isometry3d& y, const Isometry3d& x) {
    double s = 0.0;
    for (std::size_t i = 0; i < n; ++i) s += pose_residual(y, A[i], x, B[i]).squaredNorm();
    return s;
  };
  double lambda = 1e-6, cost = total(Y, X);
  for (int it = 0; it < 30; ++it) {
    Eigen::MatrixXd J(6 * static_cast<Eigen::Index>(n), 12);
    Eigen::VectorXd r(6 * static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i)
      r.segment<6>(6 * static_cast<Eigen::Index>(i)) = pose_residual(Y, A[i], X, B[i]);
    const double h = 1e-7;
    for (int p = 0; p < 12; ++p) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d[p % 6] = h;
      const Isometry3d y2 = p < 6 ? perturb(Y, d) : Y, x2 = p < 6 ? X : perturb(X, d);
      for (std::size_t i = 0; i < n; ++i)
        J.block<6, 1>(6 * static_cast<Eigen::Index>(i), p) =
            (pose_residual(y2, A[i], x2, B[i]) - r.segment<6>(6 * static_cast<Eigen::Index>(i))) /
            h;
    }
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      const Eigen::VectorXd step =
          -(JtJ + lambda * Eigen::MatrixXd::Identity(12, 12)).ldlt().solve(g);
      const Isometry3d y2 = perturb(Y, step.head<6>()), x2 = perturb(X, step.tail<6>());
      const double c2 = total(y2, x2);
      if (c2 < cost) {
        Y = y2, X = x2;
        improved = cost - c2 > 1e-18;
        cost = c2;
        lambda = std::max(1e-12, lambda * 0.3);
        if (!improved) break;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
}
}  // namespace

RobotTrackerCalibration calibrate_robot_tracker(const std::vector<Isometry3d>& A,
                                                const std::vector<Isometry3d>& B) {
  if (A.size() != B.size() || A.size() < 3) {
    throw StageError("robot calibration",
                     "needs at least 3 robot poses with tracker "
                     "measurements, got " +
                         std::to_string(A.size()));
  }
  const std::size_t n = A.size();
  Isometry3d X, Y;
  closed_form_ax_yb(A, B, X, Y);
  refine_ax_yb(A, B, X, Y);
  RobotTrackerCalibration c;
  c.T_tracker_base = Y;
  c.T_flange_markers = X;
  double sp = 0.0, sr = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Isometry3d P = Y * A[i] * X;
    const double ep = (P.translation() - B[i].translation()).norm();
    const double er = Eigen::AngleAxisd(P.linear() * B[i].linear().transpose()).angle();
    c.position_residuals_m.push_back(ep);
    c.rotation_residuals_rad.push_back(er);
    sp += ep * ep;
    sr += er * er;
    c.max_position_m = std::max(c.max_position_m, ep);
    c.max_rotation_rad = std::max(c.max_rotation_rad, er);
  }
  c.rms_position_m = std::sqrt(sp / static_cast<double>(n));
  c.rms_rotation_rad = std::sqrt(sr / static_cast<double>(n));
  return c;
}

using detail::read_pose;
using detail::write_pose;

std::string robot_calibration_yaml(const RobotTrackerCalibration& c) {
  std::ostringstream s;
  s.precision(12);
  s << "# Robot-tracker calibration (tracetwin calibrate robot): Y A_i X = B_i\n";
  write_pose(s, "tracker_base", c.T_tracker_base);
  write_pose(s, "flange_markers", c.T_flange_markers);
  s << "residuals:\n  poses: " << c.position_residuals_m.size()
    << "\n  rms_position_mm: " << c.rms_position_m * 1e3
    << "\n  max_position_mm: " << c.max_position_m * 1e3
    << "\n  rms_rotation_deg: " << c.rms_rotation_rad * 180.0 / M_PI
    << "\n  max_rotation_deg: " << c.max_rotation_rad * 180.0 / M_PI << "\n";
  return s.str();
}

RobotTrackerCalibration read_robot_calibration(hal::ConfigSection root) {
  RobotTrackerCalibration c;
  if (!root.has("tracker_base")) root.error("tracker_base", "is required");
  c.T_tracker_base = read_pose(root.section("tracker_base"));
  c.T_flange_markers = read_pose(root.section("flange_markers"));
  auto r = root.section("residuals");
  r.unsigned_integer("poses", 0);
  c.rms_position_m = 1e-3 * r.number("rms_position_mm", 0.0, 0.0, 1e6);
  c.max_position_m = 1e-3 * r.number("max_position_mm", 0.0, 0.0, 1e6);
  c.rms_rotation_rad = M_PI / 180.0 * r.number("rms_rotation_deg", 0.0, 0.0, 360.0);
  c.max_rotation_rad = M_PI / 180.0 * r.number("max_rotation_deg", 0.0, 0.0, 360.0);
  r.finish();
  root.finish();
  return c;
}

RobotTrackerCalibration read_robot_calibration(const std::string& file) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  const RobotTrackerCalibration c =
      read_robot_calibration(hal::ConfigSection::load_file(file, d));
  d->throw_if_any();
  return c;
}

std::vector<Isometry3d> plan_calibration_poses(const hal::Robot& robot, const Isometry3d& centre,
                                               int n, double spread, double tilt,
                                               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Isometry3d> out;
  std::optional<Eigen::VectorXd> q;
  for (int tries = 0; tries < 50 * n && static_cast<int>(out.size()) < n; ++tries) {
    Isometry3d T = centre;
    T.translation() += spread * Vector3d(u(rng), u(rng), u(rng));
    const Vector3d axis = Vector3d(u(rng), u(rng), 0.3 * u(rng)).normalized();
    T.linear() =
        Eigen::AngleAxisd(tilt * std::abs(u(rng)), axis).toRotationMatrix() * centre.linear();
    T.linear() = T.linear() * Eigen::AngleAxisd(0.5 * u(rng), Vector3d::UnitZ()).toRotationMatrix();
    const hal::IkResult r = robot.inverse_kinematics(T, q);
    if (!r.ok) continue;
    q = r.position_rad;
    out.push_back(T);
  }
  if (static_cast<int>(out.size()) < n) {
    throw StageError("robot calibration", "found only " + std::to_string(out.size()) + " of " +
                                              std::to_string(n) + " reachable poses");
  }
  return out;
}

CalibrationRecording record_calibration(hal::Robot& robot, hal::Tracker& tracker,
                                        const std::vector<Isometry3d>& poses,
                                        const std::string& body, double measure_s) {
  CalibrationRecording rec;
  for (const auto& T : poses) {
    hal::ToolPoseWaypoint w;
    w.pose = T;
    w.motion = hal::MotionType::Joint;
    w.joint_speed_fraction = 0.3;
    robot.move_to(w);
    const hal::RigidBodySample s = tracker.measure(body, measure_s);
    if (!s.valid) {
      ++rec.skipped;
      continue;
    }
    rec.A.push_back(robot.flange_pose());
    rec.B.push_back(s.pose);
  }
  return rec;
}

void check_calibration_residual(const RobotTrackerCalibration& c, double max_rms_m) {
  if (std::isfinite(c.max_position_m) && std::isfinite(c.rms_rotation_rad) &&
      c.rms_position_m <= max_rms_m)
    return;
  std::ostringstream m;
  m << "the residual is " << c.rms_position_m * 1e3 << " mm RMS (max " << c.max_position_m * 1e3
    << " mm) over " << c.position_residuals_m.size() << " poses, more than the "
    << max_rms_m * 1e3
    << " mm a working cell leaves (the robot's absolute error plus the tracker's noise): "
       "the tracked body is not the one on the flange, the tracker moved, or its data is wrong";
  throw StageError("robot calibration", m.str());
}

// The program's joints are solved from where the robot stands: it must stand where it was.
void return_to(hal::Robot& robot, const Eigen::VectorXd& q_home) {
  const Eigen::VectorXd q = robot.joint_state().position_rad;
  const Eigen::VectorXd vmax = robot.max_speed_rad_s();
  double t = 0.5;
  for (Eigen::Index j = 0; j < q.size() && j < q_home.size() && j < vmax.size(); ++j)
    t = std::max(t, std::abs(q_home[j] - q[j]) / (0.2 * vmax[j]));
  robot.start(hal::JointTrajectory{{t, q_home}});
  robot.wait_motion_done();
}

RobotTrackerCalibration calibrate_robot_in_place(hal::Robot& robot, hal::Tracker& tracker,
                                                 const std::string& body, int n, double spread_m,
                                                 double tilt_rad, std::uint64_t seed,
                                                 double max_rms_m) {
  const Isometry3d home = robot.flange_pose();
  const auto plan = plan_calibration_poses(robot, home, n, spread_m, tilt_rad, seed);
  const auto rec = record_calibration(robot, tracker, plan, body, 0.25);
  const RobotTrackerCalibration c = calibrate_robot_tracker(rec.A, rec.B);
  check_calibration_residual(c, max_rms_m);
  hal::ToolPoseWaypoint w;
  w.pose = home;
  w.motion = hal::MotionType::Joint;
  w.joint_speed_fraction = 0.3;
  robot.move_to(w);
  return c;
}

hal::ToolPoseTrajectory RobotProgram::trajectory() const {
  hal::ToolPoseTrajectory t;
  for (const auto& p : points) {
    hal::ToolPoseWaypoint w;
    w.pose = p.flange;
    w.motion = p.motion;
    w.speed_m_s = p.speed_m_s;
    w.joint_speed_fraction = p.joint_speed_fraction;
    t.push_back(w);
  }
  return t;
}

RobotProgram make_program(const std::vector<Isometry3d>& targets, const hal::Robot& robot,
                          const ProgramParams& params) {
  if (targets.empty()) throw StageError("program", "no targets to program");
  RobotProgram prog;
  prog.joint_names = robot.joint_names();
  std::vector<std::pair<Isometry3d, hal::MotionType>> poses;
  auto along_tool = [](const Isometry3d& T, double d) {
    return Isometry3d(T * Eigen::Translation3d(0.0, 0.0, d));
  };
  if (params.approach_m > 0.0)
    poses.emplace_back(along_tool(targets.front(), -params.approach_m), hal::MotionType::Joint);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const bool first = i == 0 && params.approach_m <= 0.0;
    poses.emplace_back(targets[i], first ? hal::MotionType::Joint : hal::MotionType::Linear);
  }
  if (params.approach_m > 0.0)
    poses.emplace_back(along_tool(targets.back(), -params.approach_m), hal::MotionType::Linear);
  std::optional<Eigen::VectorXd> seed;
  std::ostringstream failures;
  int failed = 0;
  const Eigen::VectorXd lo = robot.lower_limits_rad(), hi = robot.upper_limits_rad();
  const std::size_t offset = params.approach_m > 0.0 ? 1 : 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const hal::IkResult r = robot.inverse_kinematics(poses[k].first, seed);
    std::string what = (offset && k == 0)                  ? "approach"
                       : (offset && k + 1 == poses.size()) ? "retreat"
                                                           : "target " + std::to_string(k - offset);
    if (!r.ok) {
      const Vector3d p = poses[k].first.translation() * 1e3;
      failures << "\n  " << what << " (flange at " << p.x() << ", " << p.y() << ", " << p.z()
               << " mm): " << r.error;
      ++failed;
      continue;
    }
    for (Eigen::Index j = 0; j < r.position_rad.size(); ++j) {
      if (r.position_rad[j] < lo[j] || r.position_rad[j] > hi[j]) {
        failures << "\n  " << what << ": joint " << prog.joint_names[static_cast<std::size_t>(j)]
                 << " at " << r.position_rad[j] << " rad is beyond its limits";
        ++failed;
      }
    }
    seed = r.position_rad;
    ProgramPoint pt;
    pt.flange = poses[k].first;
    pt.q = r.position_rad;
    pt.motion = poses[k].second;
    pt.speed_m_s = params.speed_m_s;
    pt.joint_speed_fraction = params.joint_speed_fraction;
    prog.points.push_back(pt);
  }
  // Joint speeds: over a short linear move the joints change about in proportion to the
  // distance, so at speed v joint j turns at |Δq_j| v / L; keep that under margin × top speed.
  const Eigen::VectorXd vmax = robot.max_speed_rad_s();
  prog.min_speed_m_s = params.speed_m_s;
  for (std::size_t k = 1; k < prog.points.size() && failed == 0; ++k) {
    ProgramPoint& pt = prog.points[k];
    if (pt.motion != hal::MotionType::Linear) continue;
    const double L = (pt.flange.translation() - prog.points[k - 1].flange.translation()).norm();
    if (L <= 0.0) continue;
    const Eigen::VectorXd dq = pt.q - prog.points[k - 1].q;
    double v = pt.speed_m_s;
    for (Eigen::Index j = 0; j < dq.size() && j < vmax.size(); ++j)
      if (std::abs(dq[j]) > 0.0)
        v = std::min(v, params.joint_speed_margin * vmax[j] * L / std::abs(dq[j]));
    if (v < pt.speed_m_s) {
      pt.speed_m_s = v;
      ++prog.slowed_points;
      prog.min_speed_m_s = std::min(prog.min_speed_m_s, v);
    }
  }
  if (failed > 0) {
    throw StageError("program",
                     std::to_string(failed) + " of " + std::to_string(poses.size()) +
                         " poses cannot be reached; nothing was moved:" + failures.str());
  }
  return prog;
}

int pace_like(RobotProgram& program, const RobotProgram& reference, int* faster) {
  if (faster) *faster = 0;
  if (program.points.size() != reference.points.size()) return 0;
  int slowed = 0;
  for (std::size_t k = 0; k < program.points.size(); ++k) {
    ProgramPoint& p = program.points[k];
    const ProgramPoint& ref = reference.points[k];
    if (p.motion != hal::MotionType::Linear || ref.motion != hal::MotionType::Linear) continue;
    if (ref.speed_m_s < p.speed_m_s) {
      p.speed_m_s = ref.speed_m_s;
      program.min_speed_m_s = std::min(program.min_speed_m_s, p.speed_m_s);
      ++slowed;
    } else if (faster && p.speed_m_s < ref.speed_m_s) {
      ++*faster;
    }
  }
  return slowed;
}

TargetTurn largest_target_turn(const std::vector<Isometry3d>& targets) {
  TargetTurn t;
  for (std::size_t i = 1; i < targets.size(); ++i) {
    const double a =
        Eigen::AngleAxisd(targets[i - 1].linear().transpose() * targets[i].linear()).angle();
    if (a > t.angle_rad) t.angle_rad = a, t.at = i - 1;
  }
  return t;
}

std::string to_jbi(const RobotProgram& p, const std::string& date) {
  std::ostringstream s;
  char buf[160];
  s << "/JOB\r\n//NAME " << p.name << "\r\n//POS\r\n///NPOS " << p.points.size()
    << ",0,0,0,0,0\r\n///TOOL 0\r\n///POSTYPE ROBOT\r\n///RECTAN\r\n///RCONF 0,0,0,0,0,0,0,0\r\n";
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const Vector3d t = p.points[i].flange.translation() * 1e3;
    const Vector3d r = hal::rotation_rpy(p.points[i].flange.linear()) * 180.0 / M_PI;
    std::snprintf(buf, sizeof(buf), "C%05zu=%.3f,%.3f,%.3f,%.4f,%.4f,%.4f\r\n", i, t.x(), t.y(),
                  t.z(), r.x(), r.y(), r.z());
    s << buf;
  }
  s << "//INST\r\n///DATE " << date << "\r\n///ATTR SC,RW\r\n///GROUP1 RB1\r\nNOP\r\n";
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    if (pt.motion == hal::MotionType::Joint) {
      std::snprintf(buf, sizeof(buf), "MOVJ C%05zu VJ=%.2f\r\n", i,
                    100.0 * pt.joint_speed_fraction);
    } else {
      std::snprintf(buf, sizeof(buf), "MOVL C%05zu V=%.1f\r\n", i, pt.speed_m_s * 1e3);  // mm/s
    }
    s << buf;
  }
  s << "END\r\n";
  return s.str();
}

std::string to_csv(const RobotProgram& p) {
  std::ostringstream s;
  s << "index,motion,speed_mm_s,x_mm,y_mm,z_mm,qw,qx,qy,qz";
  for (const auto& n : p.joint_names) s << ",q_" << n << "_rad";
  s << "\n";
  s.precision(10);
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    const Eigen::Quaterniond q(pt.flange.linear());
    const Vector3d t = pt.flange.translation() * 1e3;
    s << i << ',' << (pt.motion == hal::MotionType::Joint ? "MOVJ" : "MOVL") << ','
      << pt.speed_m_s * 1e3 << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.w() << ','
      << q.x() << ',' << q.y() << ',' << q.z();
    for (Eigen::Index j = 0; j < pt.q.size(); ++j) s << ',' << pt.q[j];
    s << "\n";
  }
  return s.str();
}

PathAlignment align_paths(const Points& executed, const Points& desired, int max_iterations) {
  if (executed.size() < 3) {
    throw StageError("local calibration", "the recorded test run has " +
                                              std::to_string(executed.size()) +
                                              " valid points, needs at least 3");
  }
  if (desired.size() < 2) throw StageError("local calibration", "the desired path is empty");
  PathAlignment a;
  auto trimmed_rms = [&](const Points& pts) {
    auto d = distances_to_polyline(pts, desired).distances_m;
    const double lim = std::max(3.0 * median(d), 1e-6);
    double ss = 0.0;
    std::size_t k = 0;
    for (double x : d)
      if (x <= lim) ss += x * x, ++k;
    return std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, k)));
  };
  a.rms_before_m = trimmed_rms(executed);
  Isometry3d T = Isometry3d::Identity();
  Points moved = executed;
  double prev = a.rms_before_m;
  for (a.iterations = 0; a.iterations < max_iterations; ++a.iterations) {
    // Closest points on the desired polyline.
    Points target;
    target.reserve(moved.size());
    for (const auto& p : moved) target.push_back(closest_on_polyline(p, desired).point);
    std::vector<double> dist(moved.size());
    for (std::size_t i = 0; i < moved.size(); ++i) dist[i] = (moved[i] - target[i]).norm();
    const double lim = std::max(3.0 * median(dist), 1e-6);
    Points from, to;
    for (std::size_t i = 0; i < moved.size(); ++i) {
      if (dist[i] > lim) continue;
      from.push_back(moved[i]);
      to.push_back(target[i]);
    }
    a.outliers = moved.size() - from.size();
    if (from.size() < 3)
      throw StageError("local calibration", "too few consistent points to align");
    const Isometry3d step = hal::rigid_fit(from, to);
    T = step * T;
    for (auto& p : moved) p = step * p;
    const double rms = trimmed_rms(moved);
    if (std::abs(prev - rms) < 1e-9) break;
    prev = rms;
  }
  a.T = T;
  a.rms_after_m = trimmed_rms(moved);
  return a;
}

PathAlignment align_line(const Points& executed, const Points& desired) {
  if (executed.size() < 3 || desired.size() < 2) {
    throw StageError("local calibration", "a straight run needs at least 3 recorded points");
  }
  const LineFit le = fit_line(executed), ld = fit_line(desired);
  Vector3d de = le.direction, dd = ld.direction;
  if (de.dot(dd) < 0) de = -de;
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(de, dd);  // Rodrigues
  Isometry3d T = Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = le.point - T.linear() * le.point;  // turn about the executed centroid
  const Vector3d c = T * le.point;
  Vector3d shift = ld.project(c) - c;  // onto the desired line, across it
  shift -= dd * dd.dot(shift);
  T.pretranslate(shift);
  PathAlignment a;
  a.T = T;
  a.rms_before_m = distances_to_polyline(executed, desired).rms_m;
  Points moved;
  for (const auto& p : executed) moved.push_back(T * p);
  a.rms_after_m = distances_to_polyline(moved, desired).rms_m;
  return a;
}

std::vector<Isometry3d> align_path_segments(const Points& executed, const Points& desired,
                                            const std::vector<std::size_t>& breaks) {
  std::vector<std::size_t> ends{0};
  for (auto b : breaks) {
    if (b <= ends.back() || b + 1 >= desired.size()) {
      throw StageError("local calibration", "segment breaks must increase inside the path");
    }
    ends.push_back(b);
  }
  ends.push_back(desired.size() - 1);
  const std::size_t nseg = ends.size() - 1;
  std::vector<Points> seg_desired(nseg), seg_exec(nseg);
  for (std::size_t s = 0; s < nseg; ++s) {
    seg_desired[s].assign(desired.begin() + static_cast<std::ptrdiff_t>(ends[s]),
                          desired.begin() + static_cast<std::ptrdiff_t>(ends[s + 1]) + 1);
  }
  for (const auto& p : executed) {
    std::size_t best = 0;
    double bd = std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < nseg; ++s) {
      const double d = distances_to_polyline({p}, seg_desired[s]).max_m;
      if (d < bd) bd = d, best = s;
    }
    seg_exec[best].push_back(p);
  }
  std::vector<Isometry3d> per_point(desired.size());
  for (std::size_t s = 0; s < nseg; ++s) {
    const bool straight = fit_line(seg_desired[s]).rms_m < 0.1e-3;
    const Isometry3d T = straight ? align_line(seg_exec[s], seg_desired[s]).T
                                  : align_paths(seg_exec[s], seg_desired[s]).T;
    for (std::size_t i = ends[s] + (s == 0 ? 0 : 1); i <= ends[s + 1]; ++i) per_point[i] = T;
  }
  return per_point;
}

std::vector<double> correction_windows(const Points& desired,
                                       const std::vector<Eigen::VectorXd>& joints, double window_m,
                                       double max_turn_rad, double min_window_m) {
  if (joints.size() != desired.size()) {
    throw StageError("local calibration", "the test run's program has " +
                                              std::to_string(joints.size()) + " targets for " +
                                              std::to_string(desired.size()) + " path points");
  }
  const std::vector<double> s = arc_lengths(desired);
  std::vector<double> out(desired.size(), window_m);
  for (std::size_t i = 0; i < desired.size(); ++i) {
    // Grow the span about i, nearest arc length first, while no joint turns more than
    // max_turn_rad over it: the window ends short of the first point that would.
    Eigen::VectorXd lo = joints[i], hi = joints[i];
    std::size_t a = i, b = i;
    for (;;) {
      const double da = a > 0 ? s[i] - s[a - 1] : std::numeric_limits<double>::infinity();
      const double db =
          b + 1 < desired.size() ? s[b + 1] - s[i] : std::numeric_limits<double>::infinity();
      const double d = std::min(da, db);
      if (!(d <= window_m)) break;
      const std::size_t k = da <= db ? --a : ++b;
      lo = lo.cwiseMin(joints[k]);
      hi = hi.cwiseMax(joints[k]);
      if ((hi - lo).maxCoeff() > max_turn_rad) {
        out[i] = std::max(min_window_m, std::min(window_m, std::nextafter(d, 0.0)));
        break;
      }
    }
  }
  return out;
}

namespace {
// A recorded point against the desired path: its closest point's arc length, its offset from
// it (executed − closest desired), its distance, and the direction of the desired piece it lies
// on (the offset is perpendicular to it). A closest point on an inner vertex (outside a bend)
// says nothing about which way is across: such a hit counts toward the window but not the fit.
struct Hit {
  double s = 0.0;
  Vector3d offset = Vector3d::Zero();
  double distance = 0.0;
  Vector3d t = Vector3d::Zero();
  bool on_vertex = false;
};

// The desired path's direction at i: over about ±2 mm of arc (clamped at the ends), not
// between neighbours, which may lie a fraction of a millimetre apart.
Vector3d tangent_at(const Points& desired, const std::vector<double>& s, std::size_t i) {
  constexpr double h = 2e-3;
  std::size_t a = i, b = i;
  while (a > 0 && s[i] - s[a] < h) --a;
  while (b + 1 < desired.size() && s[b] - s[i] < h) ++b;
  return (desired[b] - desired[a]).normalized();
}

std::vector<Hit> hits_on(const Points& executed, const Points& desired,
                         const std::vector<double>& s) {
  std::vector<Hit> hits;
  for (const auto& p : executed) {
    const PolylinePoint c = closest_on_polyline(p, desired);
    Hit h;
    h.s = c.arc_length_m;
    h.offset = p - c.point;
    h.distance = c.distance_m;
    const auto it = std::upper_bound(s.begin(), s.end(), h.s);
    std::size_t j = it == s.begin() ? 0 : static_cast<std::size_t>(it - s.begin()) - 1;
    j = std::min(j, desired.size() - 2);
    const double into = h.s - s[j], len = s[j + 1] - s[j];
    h.on_vertex = (into < 1e-9 && j > 0) || (len - into < 1e-9 && j + 2 < desired.size());
    h.t = len > 1e-12 ? Vector3d((desired[j + 1] - desired[j]) / len) : tangent_at(desired, s, j);
    hits.push_back(h);
  }
  return hits;
}

// The error measured at the anchors, interpolated by arc length (constant beyond them). The
// whole vector, not its part along the path there: across a corner the path turns, and what
// was along the first leg is across the second.
class AnchorError {
 public:
  AnchorError(const std::vector<RestAnchor>& anchors, const Points& desired,
              const std::vector<double>& s) {
    for (const auto& a : anchors) {
      if (a.index >= desired.size())
        throw StageError("local calibration", "anchor beyond the path");
      e_.emplace_back(s[a.index], a.measured - desired[a.index]);
    }
    std::sort(e_.begin(), e_.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  }
  Vector3d at(double si) const {
    if (e_.empty()) return Vector3d::Zero();
    if (si <= e_.front().first) return e_.front().second;
    for (std::size_t k = 0; k + 1 < e_.size(); ++k) {
      if (si <= e_[k + 1].first) {
        const double w = (si - e_[k].first) / std::max(1e-12, e_[k + 1].first - e_[k].first);
        return (1 - w) * e_[k].second + w * e_[k + 1].second;
      }
    }
    return e_.back().second;
  }

 private:
  std::vector<std::pair<double, Vector3d>> e_;  // (s, measured − desired)
};
}  // namespace

std::vector<Isometry3d> local_corrections(const Points& executed, const Points& desired,
                                          double window_m, const std::vector<RestAnchor>& anchors,
                                          const std::vector<double>& windows_m) {
  if (!windows_m.empty() && windows_m.size() != desired.size())
    throw StageError("local calibration", "one window per desired point expected");
  if (executed.size() < 3 || desired.size() < 2) {
    throw StageError("local calibration", "needs a recorded run and a desired path");
  }
  if (!(window_m > 0.0)) throw StageError("local calibration", "the window must be > 0");
  const std::vector<double> s = arc_lengths(desired);
  const std::vector<Hit> hits = hits_on(executed, desired, s);
  // Tracker outliers (beyond 3× the median distance) are left out.
  std::vector<double> dist;
  for (const Hit& h : hits) dist.push_back(h.distance);
  const double lim = std::max(3.0 * median(dist), 1e-6);
  const AnchorError anchor_error(anchors, desired, s);
  // A recorded point's offset to its closest desired point is perpendicular to the path there:
  // it measures the error across the path at that place and nothing along it. The offset at i
  // is the least-squares vector o whose components across each hit's path direction t_k match
  // its offset: Σ_k P_k o = Σ_k P_k offset_k, P_k = I − t_k t_kᵀ. Where the window spans a
  // corner, the other leg's hits see what is along the path at i (a plain mean would take
  // them as zero there and leave the robot's error beside the corner). The along-path error
  // from the anchors enters as a weak prior (weight kAlongPrior per hit), which alone decides
  // it on a straight stretch.
  constexpr double kAlongPrior = 0.1;
  std::vector<Isometry3d> out(desired.size(), Isometry3d::Identity());
  for (std::size_t i = 0; i < desired.size(); ++i) {
    const double window = windows_m.empty() ? window_m : windows_m[i];
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Vector3d b = Vector3d::Zero();
    int n = 0;
    for (const Hit& h : hits) {
      if (h.distance > lim || std::abs(h.s - s[i]) > window) continue;
      ++n;
      if (h.on_vertex) continue;
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - h.t * h.t.transpose();
      A += P;
      b += P * h.offset;
    }
    if (n == 0) {
      throw StageError("local calibration", "no recorded point within " +
                                                std::to_string(window * 1e3) +
                                                " mm of desired point " + std::to_string(i));
    }
    const Vector3d t = tangent_at(desired, s, i);
    const double w = kAlongPrior * n;
    A += w * t * t.transpose();
    b += w * t * t.dot(anchor_error.at(s[i]));  // 0 without anchors
    const Vector3d offset = A.ldlt().solve(b);
    out[i] = Isometry3d(Eigen::Translation3d(-offset));
  }
  return out;
}

}  // namespace tracetwin::core
