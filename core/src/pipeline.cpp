#include "tracetwin/core/pipeline.hpp"

#include "tracetwin/core/face_boundary.hpp"

#include <chrono>
#include <exception>
#include <limits>
#include <optional>
#include <sstream>

#include "tracetwin/core/calibration.hpp"
#include "tracetwin/core/cell_calibration.hpp"
#include "tracetwin/core/errors.hpp"
#include "tracetwin/hal/rotation.hpp"

namespace tracetwin::core {

using Eigen::Isometry3d;
using Eigen::Vector3d;

Pipeline::Pipeline(hal::Tracker& tracker, hal::DepthCamera& camera, hal::Robot& robot,
                   const PipelineParams& params, const PipelineSetup& setup)
    : tracker_(tracker), camera_(camera), robot_(robot), params_(params), setup_(setup) {}

namespace {
// A real cell's demonstration (no end-of-teaching callback): how long the tracker may take to
// start recording after StartRecording, and the longest demonstration (device time, s).
constexpr double kRecordingStartTimeout = 30.0;
constexpr double kDemonstrationTimeout = 900.0;
// Joint margin a turn of the tool about its axis must gain over the first feasible turn to be
// chosen instead (rad): 5°.
constexpr double kSpinPreference = 5.0 * M_PI / 180.0;
// A tool turning more than this between two consecutive targets: the targets lie 1-2 mm apart
// and a frame's direction is a chord over ± frames.direction_window_mm (10 mm), so even a
// right-angle corner turns the tool by about 9.5° a target (test_execution); three times that
// is a path that doubles back or a normal taken from the wrong face.
constexpr double kSuspectTargetTurn = 30.0 * M_PI / 180.0;
// How long the work body is measured (s).
constexpr double kWorkMeasureSeconds = 0.3;
// A stretch of the path this long with no scanned edge near it is reported (shorter ones are
// the corner points' own gaps: MLS rounds a part's corner over 2-3 mm).
constexpr double kUnconfirmedStretch = 10e-3;
// Tool calibration: how long the robot holds each orientation of the tip in the cone (s), and
// how far it backs out of the cone along the tool axis before going home (m).
constexpr double kToolHoldSeconds = 0.5;
constexpr double kToolRetreat = 0.05;
// A path with no corner point along it runs over a face when this share of its points have the
// scanned face on both sides (share_over_face): all but its ends, where the face may stop.
constexpr double kOverFaceShare = 0.8;

// A sample the tracker marks valid must have a finite pose: NaN or inf from a device (or a
// damaged recording) is a fault that would otherwise reach the robot program.
const hal::RigidBodySample& plausible(const hal::RigidBodySample& s, const std::string& stage) {
  if (s.valid && !s.pose.matrix().allFinite()) {
    std::ostringstream m;
    m << "the tracker marked a non-finite pose of '" << s.name << "' valid at t = " << s.time_s
      << " s (position " << s.pose.translation().transpose() << ")";
    throw StageError(stage, m.str());
  }
  return s;
}

Points positions(const std::vector<Isometry3d>& T) {
  Points p;
  p.reserve(T.size());
  for (const auto& t : T) p.push_back(t.translation());
  return p;
}
}  // namespace

std::vector<Isometry3d> sample_waypoints(const Isometry3d& T_tracker_work,
                                         const std::vector<Isometry3d>& waypoints, double spacing) {
  std::vector<Isometry3d> out;
  for (std::size_t k = 0; k + 1 < waypoints.size(); ++k) {
    const Isometry3d A = T_tracker_work * waypoints[k], B = T_tracker_work * waypoints[k + 1];
    const double L = (B.translation() - A.translation()).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(L / spacing)));
    const Eigen::Quaterniond qa(A.linear()), qb(B.linear());
    for (int i = 0; i < n; ++i) {
      const double s = static_cast<double>(i) / n;
      Isometry3d T = Isometry3d::Identity();
      T.translation() = A.translation() + s * (B.translation() - A.translation());
      T.linear() = qa.slerp(s, qb).toRotationMatrix();
      out.push_back(T);
    }
  }
  out.push_back(T_tracker_work * waypoints.back());
  return out;
}

namespace {
// One run of the pipeline: the devices, the parameters, what the stages hand on to each other
// and the result they fill. Each stage is a method (below, in the order they run); all() is
// the order, with the choices the setup makes (a calibration given or made, a path given or
// taught).
class Run {
 public:
  Run(hal::Tracker& tracker, hal::DepthCamera& camera, hal::Robot& robot,
      const PipelineParams& params, const PipelineSetup& setup,
      const std::function<bool()>& demonstration_done, PipelineObserver& observer)
      : tracker_(tracker),
        camera_(camera),
        robot_(robot),
        params_(params),
        setup_(setup),
        demonstration_done(demonstration_done),
        obs(observer) {
    frames.T_flange_tcp = setup_.T_flange_tcp;
    T_body_tcp = setup_.T_toolbody_tcp;
    r.T_toolbody_tcp = T_body_tcp;
  }
  /// Every stage in order; a stage's error ends the run with the result so far.
  PipelineResult all();

 private:
  // The stages: the calibrations the setup does not give, a given path or a taught one (none
  // when only the calibrations are asked for), then the program and its runs.
  void stages();
  // Teach until the path is accepted, scan, fuse: the target frames from a demonstration.
  void taught_path();
  void stage(const std::string& name, bool compute, const std::function<void()>& body);
  void note_time(double t);
  Isometry3d measure_work(const std::string& stage_name);
  std::vector<hal::RigidBodySample> operator_take(const std::string& stage_name);
  void execute(const std::string& run, const std::vector<Isometry3d>& targets, ExecutionRecord& rec,
               const RobotProgram* pace = nullptr);
  void stage_connect_robot();
  void stage_calibrate_robot();
  void stage_calibrate_tool();
  void stage_follow_given_path();
  void stage_calibrate_scanner();
  void stage_calibrate_pen();
  void stage_teach();
  void stage_filter();
  void stage_segment();
  void stage_reconstruct_path_only();
  void stage_plan_scan_views();
  void stage_scan();
  void stage_merge();
  void stage_cloud();
  void stage_cloud_update();
  void stage_added_views(const std::vector<std::pair<double, double>>& unseen);
  void leave_out_poorly_tracked_views();
  std::vector<std::pair<double, double>> unseen_stretches() const;
  void stage_registration();
  void apply_registration(bool none);
  void stage_reconstruct();
  void stage_target_frames();
  void stage_program();
  void stage_test_run();
  void stage_local_correction();
  void stage_final_run();

  hal::Tracker& tracker_;
  hal::DepthCamera& camera_;
  hal::Robot& robot_;
  const PipelineParams& params_;
  const PipelineSetup& setup_;
  const std::function<bool()>& demonstration_done;
  PipelineObserver& obs;
  PipelineResult r;
  std::string current;                        ///< the stage running
  double first_time = -1.0, last_time = 0.0;  ///< the devices' clock over the run
  ExecutionFrames frames;
  Isometry3d T_body_tcp;                     ///< the TCP in the tool body (calibrated or given)
  Points merged;                             ///< the scans in one cloud (scan merge -> cloud)
  std::vector<Segment> segments_registered;  ///< r.segments, indexed into r.registered
  std::vector<Isometry3d> test_targets, final_targets;
};

PipelineResult Run::all() {
  try {
    stages();
  } catch (const StageError& e) {
    r.failed_stage = e.stage();
    r.error = e.what();
  } catch (const hal::ReplayDiverged& e) {
    r.failed_stage = current.empty() ? "pipeline" : current;
    r.error = e.what();
    r.replay_diverged = true;
  } catch (const std::exception& e) {
    r.failed_stage = current.empty() ? "pipeline" : current;
    r.error = e.what();
  } catch (...) {
    r.failed_stage = current.empty() ? "pipeline" : current;
    r.error = "an exception that is not a std::exception";
  }
  if (!current.empty() && !r.failed_stage.empty()) obs.stage_failed(current);
  r.simulated_seconds = first_time < 0.0 ? 0.0 : last_time - first_time;
  return std::move(r);  // the run ends here: its scans (full depth frames) are not copied
}

void Run::stages() {
  // The controller first: a run on a robot it cannot reach or power has failed, in a stage.
  stage("connect robot", false, [&] { stage_connect_robot(); });
  if (setup_.robot_calibration) {
    r.robot_calibration = *setup_.robot_calibration;
  } else {
    stage("robot calibration", false, [&] { stage_calibrate_robot(); });
  }
  frames.T_base_tracker = r.robot_calibration.T_tracker_base.inverse();
  if (!setup_.tool_tcp_given) {
    stage("tool calibration", false, [&] { stage_calibrate_tool(); });
  }

  if (!setup_.given_path.empty()) {
    if (setup_.calibrations_only) return;
    // A given path (thesis §8.1's test path): the waypoints in the work object's frame,
    // placed where the tracker sees it and sampled every given_path_spacing.
    r.fusion = "given path";
    stage("given path", false, [&] { stage_follow_given_path(); });
  } else {
    r.scanner = setup_.scanner;
    r.camera_intrinsics = camera_.intrinsics();
    if (!setup_.scanner_from_file) {
      stage("scanner calibration", false, [&] { stage_calibrate_scanner(); });
    }
    if (setup_.pen_tip_offset) {
      r.pen_tip_offset = *setup_.pen_tip_offset;
    } else {
      stage("pen calibration", false, [&] { stage_calibrate_pen(); });
    }
    if (setup_.calibrations_only) return;
    taught_path();
  }
  stage("program", true, [&] { stage_program(); });
  stage("test run", false, [&] { stage_test_run(); });
  stage("local correction", true, [&] { stage_local_correction(); });
  stage("final run", false, [&] { stage_final_run(); });
}

void Run::taught_path() {
  // The demonstration and the path made of it, until the person reviewing it accepts it.
  do {
    stage("teach", false, [&] { stage_teach(); });
    stage("filter", true, [&] { stage_filter(); });
    stage("segment", true, [&] { stage_segment(); });
    stage("reconstruct path", true, [&] { stage_reconstruct_path_only(); });
  } while (!obs.accept("path", r));
  stage("scan planning", true, [&] { stage_plan_scan_views(); });
  stage("scan", false, [&] { stage_scan(); });
  // The views' ICP is the pipeline's own computation, not the robot's motion.
  stage("scan merge", true, [&] { stage_merge(); });
  stage("cloud", true, [&] { stage_cloud(); });
  // Stretches the first scans left with no corner point get views of their own.
  if (const auto unseen = unseen_stretches(); !unseen.empty()) {
    const std::size_t before = r.scans.size();
    stage("added views", false, [&] { stage_added_views(unseen); });
    if (r.scans.size() > before) {
      stage("scan merge", true, [&] { stage_merge(); });
      stage("cloud", true, [&] { stage_cloud_update(); });
    }
  }
  stage("registration", true, [&] { stage_registration(); });
  stage("reconstruct", true, [&] { stage_reconstruct(); });
  stage("target frames", true, [&] { stage_target_frames(); });
}

void Run::note_time(double t) {
  if (first_time < 0.0) first_time = t;
  last_time = std::max(last_time, t);
}

// Runs one stage, timed. A stage the operator takes part in is taken again while the
// observer asks for it after a failure (each try is a stage in r.stages).
void Run::stage(const std::string& name, bool compute, const std::function<void()>& body) {
  const bool operator_stage = name == "pen calibration" || name == "teach";
  for (;;) {
    current = name;
    obs.stage_started(name);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      body();
    } catch (const StageError& e) {
      if (!operator_stage || !obs.retry(name, e.what())) throw;
      obs.stage_failed(name);
      continue;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.stages.push_back({name, s, compute});
    if (compute) r.compute_seconds += s;
    obs.stage_finished(name, s);
    obs.stage_result(name, r);
    return;
  }
}

Isometry3d Run::measure_work(const std::string& stage_name) {
  const hal::RigidBodySample s =
      plausible(tracker_.measure(setup_.work_body, kWorkMeasureSeconds), stage_name);
  note_time(s.time_s);
  if (!s.valid) {
    throw StageError(stage_name,
                     "the tracker does not see the work body '" + setup_.work_body + "'");
  }
  return s.pose;
}

// The pen's samples while the operator does what a stage asks (pivots it, demonstrates):
// until demonstration_done says so (the twin), or the tracker's recorded take (a real cell:
// StartRecording, then the frames that carry the recording flag).
std::vector<hal::RigidBodySample> Run::operator_take(const std::string& stage_name) {
  std::vector<hal::RigidBodySample> pen;
  if (demonstration_done) {
    while (!demonstration_done()) {
      const hal::TrackerFrame f = tracker_.next_frame();
      note_time(f.time_s);
      pen.push_back(plausible(f.body(setup_.pen_body), stage_name));
    }
  } else {
    try {
      tracker_.start_recording();
    } catch (const hal::ReplayDiverged&) {
      throw;
    } catch (const std::exception& e) {
      throw StageError(stage_name, e.what());
    }
    double first = -1.0;
    bool began = false;
    for (;;) {
      const hal::TrackerFrame f = tracker_.next_frame();
      note_time(f.time_s);
      if (first < 0.0) first = f.time_s;
      if (f.recording) {
        began = true;
        pen.push_back(plausible(f.body(setup_.pen_body), stage_name));
      } else if (began) {
        break;
      } else if (f.time_s - first > kRecordingStartTimeout) {
        throw StageError(stage_name, "the tracker has not started recording " +
                                         std::to_string(kRecordingStartTimeout) +
                                         " s after StartRecording");
      }
      if (f.time_s - first > kDemonstrationTimeout)
        throw StageError(stage_name, "the take has not ended after " +
                                         std::to_string(kDemonstrationTimeout) + " s");
    }
  }
  if (pen.empty()) throw StageError(stage_name, "the take recorded no frame");
  return pen;
}

// Executes targets (TCP frames, tracker frame): approach, the path recorded by the tracker
// while the robot is on it, rest measurements at both ends, retreat.
void Run::execute(const std::string& run, const std::vector<Isometry3d>& targets,
                  ExecutionRecord& rec, const RobotProgram* pace) {
  rec.targets = targets;
  rec.program = make_program(flange_targets(frames, targets), robot_, params_.program);
  if (rec.program.slowed_points > 0) {
    std::ostringstream m;
    m << run << ": " << rec.program.slowed_points << " linear moves slowed below "
      << params_.program.speed_m_s * 1e3 << " mm/s (down to " << rec.program.min_speed_m_s * 1e3
      << " mm/s) to keep the joints within " << 100.0 * params_.program.joint_speed_margin
      << " % of their top speed";
    r.warnings.push_back(m.str());
  }
  if (pace) {
    int faster = 0;
    const int paced = pace_like(rec.program, *pace, &faster);
    if (paced > 0) {
      std::ostringstream m;
      m << run << ": " << paced
        << " linear moves slowed to the test run's speed (the correction was measured at it)";
      r.warnings.push_back(m.str());
    }
    if (faster > 0) {
      std::ostringstream m;
      m << run << ": " << faster
        << " linear moves slower than in the test run (joint speed): the correction there was "
           "measured at another speed";
      r.warnings.push_back(m.str());
    }
  }
  hal::ToolPoseTrajectory t = rec.program.trajectory();
  const bool approach = params_.program.approach_m > 0.0;
  const std::size_t first = approach ? 1 : 0;  // index of the first path target
  const std::size_t last = t.size() - (approach ? 2 : 1);
  robot_.start(hal::ToolPoseTrajectory(t.begin(), t.begin() + static_cast<long>(first) + 1));
  robot_.wait_motion_done();
  auto rest = [&]() -> Vector3d {
    const hal::RigidBodySample s = plausible(tracker_.measure(setup_.tool_body, 0.2), run);
    note_time(s.time_s);
    if (!s.valid) {
      throw StageError(run, "the tracker does not see the tool body '" + setup_.tool_body +
                                "' at rest on the path");
    }
    return (s.pose * T_body_tcp).translation();
  };
  // The controller's joints at a tracker frame's time: the last reported, carried forward by
  // their reported velocity over the time between (none on the twin, both on its clock).
  auto reported_target = [&](double t) {
    const hal::JointState js = robot_.joint_state();
    Eigen::VectorXd q = js.position_rad;
    const double dt = t - js.time_s;
    if (js.velocity_rad_s.size() == q.size() && std::abs(dt) < 0.1) q += dt * js.velocity_rad_s;
    return target_of_flange(frames, robot_.forward_kinematics(q));
  };
  rec.start_rest = rest();
  robot_.start(hal::ToolPoseTrajectory(t.begin() + static_cast<long>(first) + 1,
                                       t.begin() + static_cast<long>(last) + 1));
  obs.on_path(run, true);
  // A stalled motion must not hang the run: allow ten times the path at the programmed
  // speed (turns of the tool slow a linear move down), plus 30 s.
  double length = 0.0;
  for (std::size_t i = 1; i < targets.size(); ++i)
    length += (targets[i].translation() - targets[i - 1].translation()).norm();
  const double budget = 10.0 * length / params_.program.speed_m_s + 30.0;
  double started = -1.0;
  while (!robot_.motion_done()) {
    const hal::TrackerFrame f = tracker_.next_frame();
    note_time(f.time_s);
    if (started < 0.0) started = f.time_s;
    if (f.time_s - started > budget) {
      throw StageError(run, "the robot has not finished the path after " +
                                std::to_string(f.time_s - started) + " s (" +
                                std::to_string(budget) + " s allowed): stalled");
    }
    const auto& tool = plausible(f.body(setup_.tool_body), run);
    if (tool.valid) {
      rec.measured.push_back((tool.pose * T_body_tcp).translation());
      rec.nominal.push_back(reported_target(f.time_s).translation());
    }
  }
  obs.on_path(run, false);
  rec.end_rest = rest();
  if (approach) {
    robot_.start(hal::ToolPoseTrajectory(t.end() - 1, t.end()));
    robot_.wait_motion_done();
  }
  if (rec.measured.size() < 3) {
    throw StageError(run, "the tracker saw the tool on only " +
                              std::to_string(rec.measured.size()) + " frames of the path");
  }
}

// The controller first: a run on a robot it cannot reach or power has failed, in a stage.
void Run::stage_connect_robot() {
  robot_.connect();
  if (!robot_.servo_on()) robot_.set_servo(true);
}

// The robot base in the tracker frame and the tool body on the flange (§7.2), from poses
// around where the robot stands.
void Run::stage_calibrate_robot() {
  r.robot_calibration = calibrate_robot_in_place(
      robot_, tracker_, setup_.tool_body, setup_.calibration_poses, setup_.calibration_spread_m,
      setup_.calibration_tilt_rad, setup_.seed, setup_.calibration_max_rms_m);
}

// The TCP in the tool body: the tip pivoted in a fixed cone (4-point TCP).
void Run::stage_calibrate_tool() {
  const Eigen::VectorXd home_q = robot_.joint_state().position_rad;
  std::vector<hal::RigidBodySample> samples;
  for (int k = 0; k < setup_.tool_poses; ++k) {
    if (!obs.tool_tip_in_cone(k, setup_.tool_poses)) {
      throw StageError("tool calibration",
                       "nobody can set the tool's tip in the calibration cone here: give "
                       "calibration.tool.body_tcp_xyz_mm (the TCP in the tool body's frame)");
    }
    // The robot holds still: every frame of the hold is a sample of the pivot.
    const int frames = static_cast<int>(std::lround(kToolHoldSeconds * tracker_.rate_hz()));
    for (int f = 0; f < std::max(1, frames); ++f) {
      const hal::TrackerFrame fr = tracker_.next_frame();
      note_time(fr.time_s);
      samples.push_back(plausible(fr.body(setup_.tool_body), "tool calibration"));
    }
  }
  PivotCalibration c;
  try {
    c = pivot_calibrate(samples);
  } catch (const StageError& e) {
    throw StageError("tool calibration", e.detail());
  }
  if (!(c.rms_residual_m <= setup_.tool_max_rms_m)) {
    std::ostringstream m;
    m << "the pivot residual is " << c.rms_residual_m * 1e3 << " mm RMS, more than "
      << setup_.tool_max_rms_m * 1e3
      << " mm (tool.max_rms_mm): the tip moved in the cone between orientations";
    throw StageError("tool calibration", m.str());
  }
  r.tool_calibration = c;
  T_body_tcp.translation() = c.tip_offset;
  r.T_toolbody_tcp = T_body_tcp;
  // The program's tool follows: the calibrated TCP through the tool body's place on the
  // flange (the robot–tracker calibration's T_flange_markers).
  frames.T_flange_tcp.translation() = r.robot_calibration.T_flange_markers * c.tip_offset;
  // Out of the cone along the tool axis, then back where the robot stood.
  hal::ToolPoseWaypoint up;
  up.pose = robot_.flange_pose();
  up.pose.translation() -= kToolRetreat * up.pose.linear().col(2);
  up.motion = hal::MotionType::Linear;
  robot_.move_to(up);
  return_to(robot_, home_q);
}

// A given path's targets placed where the tracker sees the work body.
void Run::stage_follow_given_path() {
  if (setup_.work_body.empty())
    throw StageError("given path", "a given path needs the tracked work body (work_body)");
  r.T_tracker_work_teach = measure_work("given path");
  r.targets =
      sample_waypoints(r.T_tracker_work_teach, setup_.given_path, setup_.given_path_spacing_m);
  for (const auto& T : r.targets) {
    r.reconstructed.push_back(T.translation());
    r.normals.push_back(-T.linear().col(2));
  }
}

// The scanner's mount on its tracked body (hand-eye, §5.4) from views of the work object.
void Run::stage_calibrate_scanner() {
  if (setup_.work_body.empty())
    throw StageError("scanner calibration",
                     "aims at the tracked work body (work_body); none is set: give "
                     "calibration.scanner.file instead");
  const Vector3d centre = measure_work("scanner calibration").translation();
  const HandEyeRun c = calibrate_scanner_in_place(
      robot_, tracker_, camera_, r.robot_calibration.T_tracker_base, centre, setup_.scanner,
      params_.scan, setup_.hand_eye_tilt_rad, setup_.hand_eye);
  r.scanner_calibration = c.result;
  r.scanner.T_body_scanner = c.result.T_body_scanner;
  r.scanner.depth = c.result.depth;
}

// The pen tip in the pen body: the operator pivots the pen about its tip.
void Run::stage_calibrate_pen() {
  const PivotCalibration c = pivot_calibrate(operator_take("pen calibration"));
  if (!(c.rms_residual_m <= setup_.pen_max_rms_m)) {
    std::ostringstream m;
    m << "the pivot residual is " << c.rms_residual_m * 1e3 << " mm RMS (max "
      << c.max_residual_m * 1e3 << " mm over " << c.samples << " samples), more than "
      << setup_.pen_max_rms_m * 1e3
      << " mm (pen.max_rms_mm): the tip moved while the pen was turned; pivot again";
    throw StageError("pen calibration", m.str());
  }
  r.pen_calibration = c;
  r.pen_tip_offset = c.tip_offset;
}

// The demonstration: the pen body's samples while the operator traces the path.
void Run::stage_teach() {
  r.pen = operator_take("teach");
  if (!setup_.work_body.empty()) r.T_tracker_work_teach = measure_work("teach");
}

// The tip's path, Kalman-filtered and smoothed (§6.1).
void Run::stage_filter() {
  r.demonstrated = tip_path(r.pen, r.pen_tip_offset);
  r.filtered = smooth_path(r.demonstrated, params_.filter);
}

// Resampled in space, split at corners and classified (§6.2-6.3).
void Run::stage_segment() {
  r.resampled = resample(r.filtered.positions, params_.resample.spacing_m);
  r.segments = segment_and_classify(r.resampled, params_.segment, params_.classify);
}

// The path-only reconstruction (eq. 6.10): the path the scan is planned along.
void Run::stage_reconstruct_path_only() {
  r.path_reconstructed = reconstruct_path(r.resampled, r.segments, params_.reconstruct);
}

// Scan poses along the path (eq. 5.1-5.2).
void Run::stage_plan_scan_views() {
  r.scan_targets =
      plan_scans(r.path_reconstructed, r.robot_calibration.T_tracker_base.translation(),
                 r.robot_calibration.T_tracker_base.linear().col(2), params_.scan);
}

// The views the arm can reach, taken; a view tilted back is a warning.
void Run::stage_scan() {
  const Isometry3d T_flange_scanner =
      measure_flange_scanner(robot_, tracker_, r.robot_calibration.T_tracker_base, r.scanner);
  std::vector<Isometry3d> flange;
  reachable_scan_poses(robot_, r.scan_targets, frames.T_base_tracker, T_flange_scanner,
                       params_.scan, flange, &r.scan_views);
  for (std::size_t k = 0; k < r.scan_views.size(); ++k) {
    const ScanView& v = r.scan_views[k];
    if (v.side_view < 1.0 - 1e-3) {
      // A side view turned or tilted back sees less of the face beyond the edge.
      std::ostringstream m;
      m.precision(3);
      m << "scan " << k << ": the planned view (tilted " << v.planned_tilt_rad * 180.0 / M_PI
        << "° from up) is out of reach"
        << (v.planned_error.empty() ? "" : " (" + v.planned_error + ")") << "; scanned from "
        << v.tilt_rad * 180.0 / M_PI << "°";
      if (std::abs(v.swing_rad) > 1e-6) m << ", swung " << v.swing_rad * 180.0 / M_PI << "°";
      m << " at " << v.standoff_m * 1e3 << " mm: "
        << (v.side_view < 0.5
                ? "the face beyond the edge may be unseen"
                : "it sees the face beyond the edge less directly (" +
                      std::to_string(std::lround(100 * v.side_view)) + " % of the planned view)");
      r.warnings.push_back(m.str());
    }
  }
  const Eigen::VectorXd home_q = robot_.joint_state().position_rad;
  r.scans = acquire_scans(robot_, tracker_, camera_, flange, r.scanner, params_.scan);
  // A searched view may have taken the wrist's other solution: home as before the scans.
  return_to(robot_, home_q);
  leave_out_poorly_tracked_views();
}

// Views whose scanner pose the tracker measured poorly stay out of the cloud, said; a stretch
// they alone saw gets an added view.
void Run::leave_out_poorly_tracked_views() {
  for (std::size_t k : leave_out_poorly_tracked(r.scans, params_.scan.max_marker_error_ratio))
    r.warnings.push_back("scan " + std::to_string(k) + ": left out: " + r.scans[k].left_out);
}

// The views in one cloud (tracked poses; ICP when merge_icp).
void Run::stage_merge() {
  // Only what the cloud stage keeps after its first crop (the points outside go there anyway).
  const Eigen::AlignedBox3d box = crop_box(r.path_reconstructed, params_.cloud.crop_radius_m);
  merged = merge_scans(r.scans, params_.scan, &box);
  // None there: the cloud stage says so with every point scanned counted.
  if (merged.empty()) merged = merge_scans(r.scans, params_.scan);
}

// Cropped, outliers removed, smoothed, with normals and curvature (§5.3).
void Run::stage_cloud() {
  const Vector3d scanner_origin = r.scans.front().T_tracker_scanner.translation();

  CloudParams cp = params_.cloud;
  if (cp.voxel_m < 0.0) cp.voxel_m = params_.scan.standoff_m / r.camera_intrinsics.fx;
  r.cloud_voxel_m = cp.voxel_m;
  r.cloud = process_cloud(merged, scanner_origin, r.path_reconstructed, cp);
  r.cloud_voxel_m = r.cloud.voxel_m;
  r.edges.clear();
  if (!params_.registration.none)
    r.edges = corner_points(r.cloud, params_.cloud.corner_radius_m, params_.cloud.corner_exclude_m,
                            params_.cloud.corner_sagitta_m, params_.cloud.corner_keep_unfitted);
}

// The cloud again with the added views, only around the stretches the first views left with
// no corner point near (those the views were added for, and any shorter gap): the rest of the
// cloud and its corner points stay as the first views gave them.
void Run::stage_cloud_update() {
  const std::vector<double> arc = arc_lengths(r.path_reconstructed);
  std::vector<Points> regions;
  for (const auto& [from, to] :
       edge_coverage(r.path_reconstructed, r.edges, params_.fusion.radius_m).gaps) {
    Points region;
    for (std::size_t i = 0; i < arc.size(); ++i)
      if (arc[i] >= from && arc[i] <= to) region.push_back(r.path_reconstructed[i]);
    if (!region.empty()) regions.push_back(std::move(region));
  }
  const CloudParams& cp = params_.cloud;
  const Vector3d scanner_origin = r.scans.front().T_tracker_scanner.translation();
  r.cloud = update_cloud(r.cloud, merged, scanner_origin, r.path_reconstructed, regions, cp);
  if (params_.registration.none) return;
  const std::vector<Eigen::AlignedBox3d> inner = crop_boxes(regions, cp.crop_radius_m);
  Points edges;
  for (const auto& e : r.edges)
    if (!within_any(inner, e)) edges.push_back(e);
  const Points added = corner_points(r.cloud, cp.corner_radius_m, cp.corner_exclude_m,
                                     cp.corner_sagitta_m, cp.corner_keep_unfitted, &inner);
  edges.insert(edges.end(), added.begin(), added.end());
  r.edges = std::move(edges);
}

// Stretches of the path-only path at least kUnconfirmedStretch long with no corner point within
// the fusion radius (the face beyond the edge unseen there), when views may be added. The path
// and the scan share the tracker frame (the calibrations), to within far less than the radius.
std::vector<std::pair<double, double>> Run::unseen_stretches() const {
  std::vector<std::pair<double, double>> out;
  if (params_.registration.none || r.edges.size() < 3 || params_.scan.max_added_views <= 0)
    return out;
  const EdgeCoverage c = edge_coverage(r.path_reconstructed, r.edges, params_.fusion.radius_m);
  for (const auto& g : c.gaps)
    if (g.second - g.first >= kUnconfirmedStretch) out.push_back(g);
  return out;
}

// A side view of each unseen stretch (plan_added_views), taken where the arm reaches one that
// sees the face beyond the edge; one it reaches only tilted back is left out (it would see
// nothing new) and said.
void Run::stage_added_views(const std::vector<std::pair<double, double>>& unseen) {
  const std::vector<Isometry3d> targets =
      plan_added_views(r.path_reconstructed, unseen, r.cloud.points,
                       r.robot_calibration.T_tracker_base.translation(),
                       r.robot_calibration.T_tracker_base.linear().col(2), params_.scan);
  const Isometry3d T_flange_scanner =
      measure_flange_scanner(robot_, tracker_, r.robot_calibration.T_tracker_base, r.scanner);
  const Eigen::VectorXd home_q = robot_.joint_state().position_rad;
  // A view whose scanner body the tracker fits poorly (a marker half hidden there) is taken
  // again turned a quarter about its optical axis (the same sight of the faces, the body's
  // markers turned toward other cameras), then swung 30° about the vertical through the point
  // it looks at (the scanner elsewhere in the tracked volume; cos 30° = 87 % of its sight of
  // the face beyond the edge).
  const Vector3d up = r.robot_calibration.T_tracker_base.linear().col(2);
  const std::pair<double, double> tries[] = {
      {0.0, 0.0}, {0.0, M_PI / 2.0}, {0.0, -M_PI / 2.0}, {M_PI / 6.0, 0.0}, {-M_PI / 6.0, 0.0}};
  for (std::size_t k = 0; k < targets.size(); ++k) {
    std::optional<Scan> taken;
    ScanView view;
    Isometry3d target;
    std::string why = "no reachable view sees the face beyond the edge of an unseen stretch";
    const Vector3d seen = targets[k] * Vector3d(0.0, 0.0, params_.scan.standoff_m);
    for (const auto& [swing, spin] : tries) {
      Isometry3d swung = Isometry3d::Identity();
      swung.linear() = Eigen::AngleAxisd(swing, up).toRotationMatrix();
      swung.translation() = seen - swung.linear() * seen;
      std::vector<Isometry3d> one{swung * targets[k] * Eigen::AngleAxisd(spin, Vector3d::UnitZ())},
          f;
      std::vector<ScanView> v;
      try {
        reachable_scan_poses(robot_, one, frames.T_base_tracker, T_flange_scanner, params_.scan, f,
                             &v);
      } catch (const StageError&) {
        v.clear();
      }
      if (v.empty() || v.front().side_view < 0.5) continue;
      // A view the scan cannot use (the tracker loses the scanner's body there, the frame is
      // empty) is left out: the first scans stand as they were.
      std::vector<Scan> s;
      try {
        s = acquire_scans(robot_, tracker_, camera_, {f.front()}, r.scanner, params_.scan);
      } catch (const StageError& e) {
        why = e.what();
        continue;
      }
      taken = std::move(s.front());
      view = v.front();
      target = one.front();
      if (!poorly_tracked(r.scans, *taken, params_.scan.max_marker_error_ratio)) break;
    }
    if (!taken) {
      r.warnings.push_back("added view " + std::to_string(k) + ": left out: " + why);
      continue;
    }
    view.added = true;
    r.scans.push_back(std::move(*taken));
    r.scan_views.push_back(view);
    r.scan_targets.push_back(target);
  }
  return_to(robot_, home_q);
  leave_out_poorly_tracked_views();
}

// The path registered to the corner points (§6.4), or to the face when it runs over one; the
// scan must confirm it or it is not applied.
void Run::stage_registration() {
  bool none = params_.registration.none;
  r.registration_method =
      none ? "none" : (params_.registration.direction_space ? "direction" : "location");
  if (!none) {
    // r.edges: the cloud stage's corner points.
    // Where no two faces meet near the path, the face beside it may still end there: the edge
    // of a part whose other face no reachable view saw.
    const Points boundary =
        face_boundary_points(r.path_reconstructed, r.cloud, r.edges, params_.boundary).points;
    r.boundary_points = boundary.size();
    r.edges.insert(r.edges.end(), boundary.begin(), boundary.end());
    if (!boundary.empty()) {
      std::ostringstream m;
      m << "registration: " << boundary.size() << " of the path's points have no corner point "
        << "within " << 1e3 * params_.boundary.gap_m << " mm (the face beyond the edge was not "
        << "scanned there); their edge is where the scanned face beside them ends";
      r.warnings.push_back(m.str());
    }
    if (r.edges.size() < 3) {
      // No two faces meet along the path. If it runs over a scanned face, there is no
      // edge to register to (the calibrations put path and scan in one frame) and the
      // face is fused as with `method: none`; otherwise the face beyond an edge is unseen.
      r.share_over_face =
          share_over_face(r.path_reconstructed, r.cloud.points, params_.fusion.radius_m);
      if (r.share_over_face >= kOverFaceShare) {
        none = true;
        r.registration_method = "none: the path runs over a face";
      }
    }
  }
  double none_median = 0.0;
  if (none) {
    // No edge to register to: the path must at least lie on the scanned surface.
    r.registration.T = Isometry3d::Identity();
    const auto [rms, median] = nearest_distances(r.path_reconstructed, r.cloud.points);
    r.registration.rms_m = rms;
    r.registration.starts = 0;
    none_median = median;
  } else if (r.edges.size() < 3) {
    // Every edge point had a single face around it: the faces beyond the edge were not
    // scanned, and nothing confirms the path. It goes on path-only (not accepted below).
    r.registration.T = Isometry3d::Identity();
    r.registration.rms_m = std::numeric_limits<double>::infinity();
    std::ostringstream m;
    m << "registration: no corner point (" << r.edges.size()
      << "): no face beyond the edge was scanned (" << std::lround(100 * r.share_over_face)
      << " % of the path runs over a face); the path goes on unfused";
    r.warnings.push_back(m.str());
  } else if (params_.registration.direction_space) {
    r.registration = register_path_directions(
        r.path_reconstructed, r.edges, edge_directions(r.cloud, params_.cloud.curvature_radius_m),
        params_.registration);
  } else {
    r.registration = register_path(r.path_reconstructed, r.edges, params_.registration);
  }
  // The scan must confirm the path: an ICP that ends far from the edge points (a wrong
  // edge, a scan the corner projection does not fit) is not applied, and the path-only
  // reconstruction goes on unfused.
  if (none) {
    r.registration_accepted = none_median <= params_.registration.max_pair_distance_m;
    if (!r.registration_accepted)
      r.fusion =
          "path_only: the path lies farther from the scanned surface than "
          "max_pair_distance_mm";
  } else if (r.edges.size() < 3) {
    r.fusion = "path_only: no corner point, no face beyond the edge was scanned";
  } else {
    const RegistrationVerdict v =
        judge_registration(r.registration, r.path_reconstructed, params_.registration);
    r.registration_accepted = v.accepted;
    r.registration_move_m = v.max_move_m;
    if (!v.suspect.empty()) r.warnings.push_back("calibration suspect: " + v.suspect);
    if (!v.accepted) {
      r.fusion = "path_only: the registration was refused: " + v.reason;
      r.warnings.push_back("registration refused: " + v.reason + "; the path goes on unfused");
    }
  }
  apply_registration(none);
}

// The accepted registration applied to the path-only reconstruction; the segments the scanned
// edge does not confirm reconstructed again as curved; the ends trimmed where the edge ends;
// where no edge point lies near the path, a warning.
void Run::apply_registration(bool none) {
  if (!r.registration_accepted) r.registration.T = Isometry3d::Identity();
  for (const auto& p : r.path_reconstructed) r.registered.push_back(r.registration.T * p);
  std::vector<Segment> segments = r.segments;
  PathEnds ends;  // where the scanned edge ends; the segments follow the new indices
  if (r.registration_accepted && !r.edges.empty()) {
    // The ends where the hand's were, then cut where the scanned edge ends.
    auto trimmed = [&](const Points& registered) {
      PathEnds hand;
      hand.path = registered;
      if (params_.ends.hand_ends && !r.registration.T.isApprox(Isometry3d::Identity()))
        hand = keep_hand_ends(registered, r.path_reconstructed);
      PathEnds e = trim_path_ends(hand.path, r.edges, params_.ends,
                                  EndFaces{&r.cloud.points, &r.cloud.normals});
      e.first += hand.first;
      e.trimmed_end += hand.trimmed_end;
      return e;
    };
    ends = trimmed(r.registered);
    // A line or arc the scanned edge along it is not: that stretch is reconstructed as
    // curved from the hand's path. Judged over the points the ends keep: a path that runs on
    // past the edge's end meets the crossing edge there.
    const std::size_t keep_to =
        r.registered.size() - std::min(ends.trimmed_end, r.registered.size());
    segments =
        segments_the_scan_confirms(r.registered, r.segments, r.edges, params_.fusion.confirm_band_m,
                                   params_.fusion.confirm_rms_m, ends.first, keep_to);
    for (std::size_t k = 0; k < segments.size(); ++k)
      r.segments_demoted += segments[k].kind != r.segments[k].kind;
    r.segments_confirmed = segments;
    if (r.segments_demoted > 0) {
      r.registered.clear();
      for (const auto& p : reconstruct_path(r.resampled, segments, params_.reconstruct))
        r.registered.push_back(r.registration.T * p);
      ends = trimmed(r.registered);
    }
  } else {
    ends.path = r.registered;
  }
  r.trimmed_start = ends.first;
  r.trimmed_end = ends.trimmed_end;
  segments_registered = segments_within(segments, ends);
  r.registered = std::move(ends.path);
  if (r.registration_accepted && !none && r.edges.size() >= 3) {
    // Where no edge point lies near the path, the face beyond it was not seen: the path
    // is the demonstration's there, and the report says where.
    r.edge_coverage = edge_coverage(r.registered, r.edges, params_.fusion.radius_m);
    const EdgeCoverage& c = r.edge_coverage;
    if (c.gap_to_m - c.gap_from_m >= kUnconfirmedStretch) {
      std::ostringstream m;
      m.precision(3);
      m << "registration: the scanned edge confirms " << std::lround(100 * c.share)
        << " % of the path; from " << c.gap_from_m * 1e3 << " to " << c.gap_to_m * 1e3
        << " mm along it no edge point lies within " << params_.fusion.radius_m * 1e3
        << " mm (fusion.radius_mm): there the path is the demonstration's (the face beyond "
           "the edge was not scanned there)";
      r.warnings.push_back(m.str());
    }
  }
}

// The surface fusion (eq. 6.13), and each line or arc through its edge points.
void Run::stage_reconstruct() {
  if (!setup_.surface_fusion) r.fusion = "path_only: calibration.surface_fusion is off";
  // Unfused when the registration was not accepted: the scan did not confirm the path.
  r.reconstructed =
      setup_.surface_fusion && r.registration_accepted
          ? reconstruct_with_surface(r.registered, r.edges, r.cloud.points, params_.fusion)
          : r.registered;
  if (setup_.surface_fusion && r.registration_accepted && params_.fusion.segment_fit &&
      !r.edges.empty())
    r.reconstructed = fuse_segments_with_edges(r.registered, segments_registered, r.edges,
                                               r.reconstructed, params_.fusion, &r.segments_fitted);
  // Projection onto lines, circles and the surface moves points along the path too: the
  // pen's landing (mostly normal to the surface) left the first two points 0.005–0.19 mm
  // apart on every scenario. Resampled again, the targets are evenly spaced, and a
  // direction taken between neighbours is the path's.
  r.reconstructed = resample(r.reconstructed, params_.resample.spacing_m);
}

// A tool frame per point from the scanned normals (§6.6).
void Run::stage_target_frames() {
  // Where two faces meet at the path, the tool works on the one the scanner looked down
  // on: the mean direction toward all the views (a searched side view alone can face
  // the face beyond the edge more than the top).
  const Vector3d centre = pca(r.reconstructed).mean;
  Vector3d toward = Vector3d::Zero();
  for (const Scan& sc : r.scans)
    if (sc.left_out.empty()) toward += (sc.T_tracker_scanner.translation() - centre).normalized();
  r.normals = path_normals(r.reconstructed, r.cloud, params_.frames.normal_radius_m,
                           toward.normalized(), params_.frames.normal_slab_m);
  r.normals = smooth_normals(r.reconstructed, r.normals, params_.frames.smoothing_m);
  ContactFrameOptions co;
  co.direction_window_m = params_.frames.direction_window_m;
  if (params_.frames.symmetric_tool) co.fixed_x = pca(r.reconstructed).axes.col(0);
  r.targets = setup_.contact_task
                  ? contact_frames(r.reconstructed, r.normals, co)
                  : non_contact_frames(r.reconstructed, r.normals,
                                       r.robot_calibration.T_tracker_base.translation());
}

// The robot program, every target reachable, with the tool's turn about its axis that keeps
// the joints farthest from their limits.
void Run::stage_program() {
  // Every target must be reachable before anything moves, the final ones too. The contact
  // tool is symmetric about its axis, so the turn about it is free: of 0°, 90°, 180°
  // (x = −D, §6.6) and 270°, the one keeping the joints farthest from their limits is
  // used (a wrist joint near a limit cannot follow the small turns along a real path).
  const Eigen::VectorXd lo = robot_.lower_limits_rad(), hi = robot_.upper_limits_rad();
  // The smallest distance to a joint limit over the program's joint targets.
  auto margin = [&](const RobotProgram& p) {
    double m = 1e9;
    for (const auto& pt : p.points)
      for (Eigen::Index k = 0; k < pt.q.size(); ++k)
        if (hi[k] > lo[k]) m = std::min({m, pt.q[k] - lo[k], hi[k] - pt.q[k]});
    return m;
  };
  const std::vector<Isometry3d> base = r.targets;
  double best = -1.0;
  bool feasible = false;
  std::string first_error;
  for (const double spin_deg : {0.0, 180.0, 90.0, 270.0}) {
    std::vector<Isometry3d> finals, tests;
    for (const auto& T : base) {
      finals.push_back(T * Eigen::AngleAxisd(spin_deg * M_PI / 180.0, Vector3d::UnitZ()));
      tests.push_back(finals.back() * Eigen::Translation3d(0, 0, -setup_.test_offset_m));
    }
    try {
      const double m =
          std::min(margin(make_program(flange_targets(frames, finals), robot_, params_.program)),
                   margin(make_program(flange_targets(frames, tests), robot_, params_.program)));
      // A turn must gain clearly over the first feasible one: a near tie would flip with
      // noise between runs (and a real controller's joint readings), changing the arm's
      // configuration and with it the kinematic errors the program meets.
      if (!feasible || m > best + kSpinPreference) {
        feasible = true;
        best = m, r.targets = finals, test_targets = tests, r.tool_spin_deg = spin_deg;
      }
    } catch (const StageError& e) {
      if (first_error.empty()) first_error = e.what();
    }
    // A non-contact frame's turn is chosen by §6.6; a given path's is given.
    if (!setup_.contact_task || !setup_.given_path.empty()) break;
  }
  if (!feasible) throw StageError("program", first_error.substr(first_error.find(':') + 2));
  r.joint_margin_rad = best;
  const TargetTurn turn = largest_target_turn(r.targets);
  r.max_target_turn_rad = turn.angle_rad;
  if (turn.angle_rad > kSuspectTargetTurn) {
    const std::size_t i = turn.at;
    std::ostringstream m;
    m << "program: the tool turns " << std::lround(r.max_target_turn_rad * 180.0 / M_PI)
      << "° between targets " << i << " and " << i + 1 << " ("
      << 1e3 * (r.targets[i + 1].translation() - r.targets[i].translation()).norm()
      << " mm apart): the path doubles back or a normal is taken from another face there";
    r.warnings.push_back(m.str());
  }
}

// The program offset along the tool axis, run and measured by the tracker (§7.3).
void Run::stage_test_run() {
  // The work object may have moved since teaching: the program follows it (eq. 7.4's
  // T_T^Wnew (T_T^Wold)⁻¹), applied here to the targets so that the test run, the local
  // correction and the final run all work where the object is now.
  Isometry3d M = Isometry3d::Identity();
  if (!setup_.work_body.empty()) {
    r.T_tracker_work_now = measure_work("test run");
    M = r.T_tracker_work_now * r.T_tracker_work_teach.inverse();
  }
  r.execution_targets.clear();
  for (const auto& T : r.targets) r.execution_targets.push_back(M * T);
  for (auto& T : test_targets) T = M * T;
  try {
    make_program(flange_targets(frames, r.execution_targets), robot_, params_.program);
  } catch (const StageError& e) {
    throw StageError("test run", std::string("the moved work object: ") + e.what());
  }
  execute("test run", test_targets, r.test_run);
}

// Per target, the offset between the measured and the wanted test run (eq. 7.1-7.3).
void Run::stage_local_correction() {
  const Points want = positions(test_targets);
  // The test program's joints at its targets (it adds an approach and a retreat).
  const auto& pts = r.test_run.program.points;
  const std::size_t first = pts.size() == want.size() + 2 ? 1 : 0;
  std::vector<Eigen::VectorXd> joints;
  for (std::size_t i = 0; i < want.size() && first + i < pts.size(); ++i)
    joints.push_back(pts[first + i].q);
  r.correction_windows =
      correction_windows(want, joints, setup_.correction_window_m, setup_.correction_max_turn_rad,
                         setup_.correction_min_window_m);
  r.corrections =
      local_corrections(r.test_run.measured, want, setup_.correction_window_m,
                        {{0, r.test_run.start_rest}, {want.size() - 1, r.test_run.end_rest}},
                        r.correction_windows, r.test_run.nominal);
  for (std::size_t i = 0; i < r.execution_targets.size(); ++i)
    final_targets.push_back(r.corrections[i] * r.execution_targets[i]);
}

// The corrected program, run and measured.
void Run::stage_final_run() {
  execute("final run", final_targets, r.final_run, &r.test_run.program);
}
}  // namespace

PipelineResult Pipeline::run(const std::function<bool()>& demonstration_done,
                             PipelineObserver* observer) {
  PipelineObserver none;
  return Run(tracker_, camera_, robot_, params_, setup_, demonstration_done,
             observer ? *observer : none)
      .all();
}

std::vector<std::string> Pipeline::stages() const {
  // The same choices as run(): the calibrations the setup does not give, then a given path or a
  // taught one (none when the run stops after the calibrations), then the program and its runs.
  const bool path = !setup_.calibrations_only;
  std::vector<std::string> s{"connect robot"};
  if (!setup_.robot_calibration) s.push_back("robot calibration");
  if (!setup_.tool_tcp_given) s.push_back("tool calibration");
  if (!setup_.given_path.empty()) {
    if (path) s.push_back("given path");
  } else {
    if (!setup_.scanner_from_file) s.push_back("scanner calibration");
    if (!setup_.pen_tip_offset) s.push_back("pen calibration");
    if (path)
      for (const char* n :
           {"teach", "filter", "segment", "reconstruct path", "scan planning", "scan", "scan merge",
            "cloud", "registration", "reconstruct", "target frames"})
        s.push_back(n);
  }
  if (path)
    for (const char* n : {"program", "test run", "local correction", "final run"}) s.push_back(n);
  return s;
}

}  // namespace tracetwin::core
