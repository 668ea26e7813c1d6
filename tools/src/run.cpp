// `tracetwin run`: wires the scenario's devices, runs core::Pipeline headless, evaluates it
// against the ground truth and writes the report, the programs and the depth images.
#include "run.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "evaluate.hpp"
#include "images.hpp"
#include "json_text.hpp"
#include "output_folder.hpp"
#include "parameters.hpp"
#include "recording.hpp"
#include "report_html.hpp"
#include "report_json.hpp"
#include "tracetwin/core/cell_calibration.hpp"
#include "tracetwin/core/pipeline.hpp"
#include "tracetwin/drivers/replay.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/operator.hpp"
#include "tracetwin/sim/scene_geometry.hpp"
#include "tracetwin/sim/sim_kinect.hpp"
#include "tracetwin/sim/sim_tracker.hpp"
#include "training_score.hpp"
#include "twin_operator.hpp"

namespace tracetwin::tools {

namespace {

// Where a calibrated scanner (mount T, the camera's correction c) puts the points of a surface
// at depth z facing it, against where they are (true mount, true intrinsics, the device's
// distortion added to the depth it reports): {rms, max} over a 9 × 7 pixel grid.
std::pair<double, double> scanner_points_error(const Eigen::Isometry3d& T,
                                               const core::DepthCorrection& c,
                                               const Eigen::Isometry3d& T_true,
                                               const sim::DepthCameraTruth& truth,
                                               const hal::CameraIntrinsics& K, double z) {
  const hal::CameraIntrinsics Kt = sim::kinect_true_intrinsics(K, truth);
  double ss = 0.0, max = 0.0;
  int n = 0;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 7; ++j) {
      const double u = (K.width - 1) * i / 8.0, v = (K.height - 1) * j / 6.0;
      const Eigen::Vector3d real = T_true * Kt.unproject(u, v, z);
      const double reported = z + sim::kinect_distortion_m(truth, Kt, u, v, z);
      const Eigen::Vector3d placed = T * c.apply(K.unproject(u, v, reported));
      const double e = (placed - real).norm();
      ss += e * e;
      max = std::max(max, e);
      ++n;
    }
  return {std::sqrt(ss / n), max};
}

void write_file(const std::string& file, const std::string& text) {
  std::ofstream f(file, std::ios::binary);
  if (!f) throw std::runtime_error("cannot create " + file + ": " + std::strerror(errno));
  if (!(f << text) || !f.flush())
    throw std::runtime_error("cannot write " + file + ": " + std::strerror(errno));
}

// ASCII PLY (MeshLab, CloudCompare, PCL read it): points in the tracker frame in metres, with
// normals when given.
void write_ply(const std::string& file, const core::Points& points,
               const std::vector<Eigen::Vector3d>* normals = nullptr) {
  std::ostringstream o;
  o << "ply\nformat ascii 1.0\ncomment tracetwin, tracker frame, metres\nelement vertex "
    << points.size() << "\nproperty double x\nproperty double y\nproperty double z\n";
  if (normals) o << "property double nx\nproperty double ny\nproperty double nz\n";
  o << "end_header\n";
  o.precision(9);
  for (std::size_t i = 0; i < points.size(); ++i) {
    o << points[i].x() << ' ' << points[i].y() << ' ' << points[i].z();
    if (normals)
      o << ' ' << (*normals)[i].x() << ' ' << (*normals)[i].y() << ' ' << (*normals)[i].z();
    o << '\n';
  }
  write_file(file, o.str());
}

}  // namespace

namespace {
// The true curve of a given path (calibration.given_path): its waypoints placed by the work
// body's true pose, every millimetre; normals the tool axis reversed.
sim::TaskCurve given_path_truth(const sim::World& world, const sim::GroundTruth& truth,
                                const std::vector<Eigen::Isometry3d>& waypoints) {
  const Eigen::Isometry3d T = truth.T_tracker_world() * world.body_pose(world.body_id("work"));
  sim::TaskCurve c;
  c.name = "given_path";
  for (const auto& P : core::sample_waypoints(T, waypoints, 1e-3)) {
    c.points.push_back(P.translation());
    c.normals.push_back(-P.linear().col(2));
  }
  return c;
}
}  // namespace

namespace {
// The run as a command that gives it again (the scenario, its seed, the overrides).
std::string run_command(const LoadedScenario& ls, const RunOptions& opt) {
  std::string c = "tracetwin run ";
  if (!opt.replay_dir.empty()) {
    c += "--replay " + opt.replay_dir;
    for (const auto& o : opt.replay_overrides) c += " --set " + o;
    return c;
  }
  c += ls.scenario.file + " --seed " + std::to_string(ls.scenario.seed);
  for (const auto& o : ls.overrides) c += " --set " + o;
  return c;
}

// The workpiece and its platform as triangles in the tracker frame (the twin's own geometry,
// where it is now): boxes and meshes as they are, cylinders as 32-sided prisms.
std::vector<ReportMesh> workpiece_meshes(const std::shared_ptr<sim::World>& world_ptr) {
  const sim::World& world = *world_ptr;
  std::vector<ReportMesh> out;
  const sim::GroundTruth truth(world_ptr);
  const Eigen::Isometry3d T_tw = truth.T_tracker_world();
  for (const sim::SceneGeom& g : sim::scene_geometry(world)) {
    if (g.body_name != "workpiece" && g.body_name != "work") continue;
    ReportMesh m;
    m.name = g.body_name == "workpiece" ? "workpiece" : "work platform";
    m.colour = g.body_name == "workpiece" ? "#c9a26b" : "#999";
    const Eigen::Isometry3d T = T_tw * world.body_pose(world.body_id(g.body_name)) * g.T_body_geom;
    if (g.type == "mesh") {
      for (std::size_t v = 0; v + 2 < g.vertices.size(); v += 3)
        m.vertices.push_back(T *
                             Eigen::Vector3d(g.vertices[v], g.vertices[v + 1], g.vertices[v + 2]));
      m.faces = g.faces;
    } else if (g.type == "box") {
      for (int c = 0; c < 8; ++c)
        m.vertices.push_back(T * Eigen::Vector3d((c & 1 ? 1 : -1) * g.size.x(),
                                                 (c & 2 ? 1 : -1) * g.size.y(),
                                                 (c & 4 ? 1 : -1) * g.size.z()));
      m.faces = {0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
                 2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
    } else if (g.type == "cylinder") {
      constexpr int kSides = 32;
      for (int k = 0; k < kSides; ++k) {
        const double a = 2.0 * M_PI * k / kSides;
        for (double z : {-g.size.y(), g.size.y()})
          m.vertices.push_back(
              T * Eigen::Vector3d(g.size.x() * std::cos(a), g.size.x() * std::sin(a), z));
      }
      m.vertices.push_back(T * Eigen::Vector3d(0, 0, -g.size.y()));
      m.vertices.push_back(T * Eigen::Vector3d(0, 0, g.size.y()));
      const int bottom = 2 * kSides, top = bottom + 1;
      for (int k = 0; k < kSides; ++k) {
        const int a0 = 2 * k, a1 = 2 * k + 1, b0 = 2 * ((k + 1) % kSides), b1 = b0 + 1;
        m.faces.insert(m.faces.end(), {a0, b0, b1, a0, b1, a1, bottom, b0, a0, top, a1, b1});
      }
    } else {
      continue;
    }
    out.push_back(std::move(m));
  }
  return out;
}
}  // namespace

namespace {
// The run behind run_scenario; `phase` names what it is doing for an error that escapes it.
int run_and_write(const LoadedScenario& ls, OutputFolder& out, const RunOptions& opt,
                  std::string& phase) {
  namespace fs = std::filesystem;
  phase = "devices";
  const bool replay = !opt.replay_dir.empty(), record = !opt.record_dir.empty();
  if (replay && record) throw std::invalid_argument("run: --record and --replay together");
  std::unique_ptr<Devices> devices;
  RecordedRun recording;
  std::optional<ReplayReport> replay_report;
  hal::Robot* pendant = nullptr;  // the robot as the twin's operator jogs it
  if (replay) {
    phase = "replay";
    recording = read_recorded_run(opt.replay_dir);
    const drivers::RecordingFiles files(opt.replay_dir);
    devices = std::make_unique<Devices>();
    // One order across the devices: a call made in another order than recorded diverges.
    const auto order = std::make_shared<drivers::CallOrder>();
    devices->tracker = drivers::replay_tracker(files.tracker, recording.id, order);
    devices->camera = drivers::replay_camera(files.camera, recording.id, order);
    devices->robot = drivers::replay_robot(files.robot, recording.id, order);
  } else {
    DeviceWrappers wrap = opt.wrap;
    if (record) {
      recording = begin_recording(opt.record_dir, ls.scenario.file, ls.overrides, ls.twin);
      const drivers::RecordingFiles files(opt.record_dir);
      const auto order = std::make_shared<drivers::CallOrder>();
      auto inner_t = wrap.tracker;
      auto inner_c = wrap.camera;
      auto inner_r = wrap.robot;
      const std::string id = recording.id;
      wrap.tracker = [=](std::unique_ptr<hal::Tracker> t) {
        return drivers::record_tracker(inner_t ? inner_t(std::move(t)) : std::move(t),
                                       files.tracker, id, order);
      };
      wrap.camera = [=](std::unique_ptr<hal::DepthCamera> c) {
        return drivers::record_camera(inner_c ? inner_c(std::move(c)) : std::move(c), files.camera,
                                      id, order);
      };
      wrap.robot = [=, &pendant](std::unique_ptr<hal::Robot> r) {
        pendant = r.get();  // the twin's operator jogs with the pendant, unrecorded
        return drivers::record_robot(inner_r ? inner_r(std::move(r)) : std::move(r), files.robot,
                                     id, order);
      };
    }
    devices = make_devices(ls, wrap);
    if (!pendant) pendant = devices->robot.get();
  }
  const auto& world = devices->world;
  auto& robot = devices->robot;
  auto& tracker = devices->tracker;
  auto& camera = devices->camera;
  TruthRecorder rec(world);
  rec.progress = opt.progress;
  rec.also = opt.observer;
  phase = "pipeline";
  core::PipelineSetup setup = ls.setup;
  setup.calibrations_only = !opt.calibration_file.empty();
  core::Pipeline pipeline(*tracker, *camera, *robot, ls.pipeline, setup);
  core::PipelineResult r;
  sim::TaskCurve curve, curve_now;
  bool have_truth = world != nullptr;
  std::optional<Eigen::Vector3d> true_pen_tip;  // the real tip (cell.errors.pen_tip), pen frame
  if (world && !person_demonstrates(ls.scenario))  // a person's real pen: not the twin's
    true_pen_tip = world->site_offset(world->site_id("pen_tip"));
  std::optional<Eigen::Vector3d> true_tcp;  // the tool's real tip (cell.errors.tool_tcp)
  if (world) true_tcp = world->site_offset(world->site_id("tcp"));
  std::optional<sim::DepthCameraTruth> true_camera;  // the Kinect's real intrinsics, distortion
  if (world) true_camera = world->depth_camera_truth();
  std::optional<Eigen::Isometry3d> true_mount;  // the real scanner mount, scanner body frame
  if (world)
    true_mount = world->body_pose(world->body_id("scanner")).inverse() *
                 world->camera_pose(world->camera_id("kinect_depth"));
  // The run's wall time, from the pipeline's start to its end (with the twin's simulation).
  const auto wall0 = std::chrono::steady_clock::now();
  if (replay) {
    if (recording.twin) {
      // The truth first: another recording's is refused before anything runs.
      phase = "replay";
      const RecordedTruth t =
          read_truth((fs::path(opt.replay_dir) / "truth.rec").string(), recording.id, rec);
      curve = t.curve;
      curve_now = t.curve_now;
      true_pen_tip = t.pen_tip;
      true_mount = t.T_body_scanner;
      true_camera = t.depth_camera;
      true_tcp = t.tool_tcp;
      have_truth = true;
      phase = "pipeline";
      rec.on_tool_tip = [](int, int) { return true; };  // the recording holds the frames
      // A person's take ended with the real tracker's take: the recorded frames say when.
      r = pipeline.run(person_demonstrates(ls.scenario)
                           ? std::function<bool()>{}
                           : drivers::replay_demonstration_done(*tracker),
                       &rec);
    } else {
      r = pipeline.run({}, &rec);
    }
    // A run that completed must have used every recorded event: bytes left over are appended
    // or another run's.
    phase = "replay";
    if (r.failed_stage.empty()) drivers::check_replay_finished(*tracker, *camera, *robot);
    replay_report = ReplayReport{opt.replay_dir, opt.replay_overrides, {}, {}, {}};
    for (const auto& st : r.stages) replay_report->replayed.push_back(st.name);
    if (r.replay_diverged && !opt.replay_overrides.empty()) {
      // New parameters took the run off the recording: the stages from there on are not
      // replayed, and nothing the recorded run measured in them is reported as this run's.
      replay_report->diverged = r.error;
      bool from_here = false;
      for (const auto& st : pipeline.stages()) {
        from_here = from_here || st == r.failed_stage;
        if (from_here) replay_report->not_replayed.push_back(st);
      }
      auto tcp = rec.tcp();
      for (const auto& st : replay_report->not_replayed) tcp.erase(st);
      rec.set_tcp(std::move(tcp));
    }
  } else if (world) {
    const sim::GroundTruth truth(world);
    const bool given = !ls.setup.given_path.empty();
    curve =
        given ? given_path_truth(*world, truth, ls.setup.given_path) : truth.curve(ls.cell.task);
    if (opt.on_devices) opt.on_devices(world, curve);
    // The twin's operator, unless a person demonstrates at a real tracker (then the twin's pen
    // follows the real one, and the take ends when the real take does).
    std::optional<sim::Operator> op;
    if (!person_demonstrates(ls.scenario)) {
      op.emplace(world, ls.operator_settings);
      // The pen lies beside the table until the operator picks it up to calibrate or teach.
      op->hold(twin_operator::pen_away());
    }
    rec.on_stage = [&](const std::string& stage, bool started) {
      if (stage == "test run" && started && ls.cell.T_world_work_moved) {
        world->set_mocap_pose(world->body_id("work"), *ls.cell.T_world_work_moved);
        world->advance(0.05);  // let the platform settle where the operator put it
      }
      if (!op || (stage != "teach" && stage != "pen calibration")) return;
      if (!started)
        op->hold(twin_operator::pen_away());
      else if (stage == "teach")
        op->start(curve);
      else
        twin_operator::pivot(*op);
    };
    if (auto* sim_robot = dynamic_cast<sim::SimRobot*>(pendant))
      rec.on_tool_tip = [&world, sim_robot](int pose, int poses) {
        return twin_operator::tool_tip_in_cone(*sim_robot, *world, pose, poses);
      };
    std::function<bool()> done;
    if (op) done = [&] { return op->done() || (opt.take_stopped && opt.take_stopped()); };
    if (record) done = drivers::record_demonstration_done(*tracker, done);
    r = pipeline.run(done, &rec);
    curve_now = given ? given_path_truth(*world, truth, ls.setup.given_path)
                      : truth.curve(ls.cell.task);  // where the object is now
    if (record)
      write_truth((fs::path(opt.record_dir) / "truth.rec").string(), recording.id,
                  {curve, curve_now, true_pen_tip, *true_tcp, *true_mount, *true_camera}, rec);
  } else {
    // Real devices: the tracker records the demonstration (teach stage), no ground truth.
    r = pipeline.run({}, &rec);
  }
  const double wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (setup.calibrations_only) {
    if (!r.failed_stage.empty()) throw std::runtime_error(r.error);
    phase = "outputs";
    const std::string yaml = core::cell_calibration_yaml(r, setup);
    const fs::path f(opt.calibration_file);
    if (!f.parent_path().empty()) fs::create_directories(f.parent_path());
    write_file(f.string(), yaml);
    std::cout << yaml;
    if (world && true_tcp && true_mount) {  // the twin knows the truth
      const Eigen::Vector3d axis(0.0, 0.0, ls.pipeline.scan.standoff_m);
      std::cout << "# against the twin's truth: ";
      if (true_pen_tip)
        std::cout << "pen tip " << (r.pen_tip_offset - *true_pen_tip).norm() * 1e3 << " mm, ";
      std::cout << "TCP " << (r.T_toolbody_tcp.translation() - *true_tcp).norm() * 1e3
                << " mm, scanner mount "
                << (r.scanner.T_body_scanner * axis - *true_mount * axis).norm() * 1e3
                << " mm at the stand-off\n";
    }
    std::cout << "# written to " << f.string() << "\n";
    out.commit();
    return 0;
  }
  phase = "evaluation";
  Evaluation ev = evaluate(r, have_truth ? &curve : nullptr, have_truth ? &curve_now : nullptr, rec,
                           ls.setup.test_offset_m, ls.expect);

  if (true_pen_tip && (r.pen_calibration || ls.setup.pen_tip_offset) && !r.pen.empty())
    ev.pen_tip_error_mm = (r.pen_tip_offset - *true_pen_tip).norm() * 1e3;
  if (true_tcp) ev.tool_tcp_error_mm = (r.T_toolbody_tcp.translation() - *true_tcp).norm() * 1e3;
  if (true_mount && !r.scans.empty()) {
    const Eigen::Isometry3d& T = r.scanner.T_body_scanner;
    const Eigen::Vector3d axis(0.0, 0.0, ls.pipeline.scan.standoff_m);
    ev.scanner_mount_error = Evaluation::MountError{
        (T.translation() - true_mount->translation()).norm() * 1e3,
        Eigen::AngleAxisd(true_mount->linear().transpose() * T.linear()).angle() * 180.0 / M_PI,
        (T * axis - *true_mount * axis).norm() * 1e3,
        (true_mount->inverse() * T).translation() * 1e3};
    if (true_camera) {
      const auto [rms, max] =
          scanner_points_error(T, r.scanner.depth, *true_mount, *true_camera, camera->intrinsics(),
                               ls.pipeline.scan.standoff_m);
      ev.scanner_mount_error->points_rms_mm = rms * 1e3;
      ev.scanner_mount_error->points_max_mm = max * 1e3;
      ev.scanner_mount_error->true_focal_scale_pct = true_camera->focal_scale * 100.0;
    }
  }
  // The twin's tracker inside a live view's wrapper too; not a recording's: its replay cannot
  // report these views, and a replay's report equals its recording's number for number.
  if (const auto* st =
          dynamic_cast<const sim::SimTracker*>(record ? tracker.get() : devices->made_tracker))
    for (const auto& v : st->view_stats()) {
      const double n = v.views ? static_cast<double>(v.views) : 1.0;
      ev.tracker_views.push_back({v.body, static_cast<double>(v.partly_hidden) / n,
                                  static_cast<double>(v.rays_dropped) / n});
    }

  const auto* sim_kinect = dynamic_cast<const sim::SimKinect*>(camera.get());
  if (sim_kinect && have_truth && !replay) {
    const Eigen::Isometry3d T_tw = sim::GroundTruth(world).T_tracker_world();
    const Eigen::Vector3d axis(0.0, 0.0, ls.pipeline.scan.standoff_m);
    for (const core::Scan& s : r.scans) {
      // The capture nearest the tracked pose (the robot holds still while a scan is taken).
      const Eigen::Isometry3d* best = nullptr;
      double bd = 1e18;
      for (const auto& T : sim_kinect->capture_poses()) {
        const double d = ((T_tw * T).translation() - s.T_tracker_scanner.translation()).norm();
        if (d < bd) bd = d, best = &T;
      }
      if (!best) break;
      const Eigen::Isometry3d T_true = T_tw * *best;
      Evaluation::ScanPose e;
      e.position_mm = bd * 1e3;
      const Eigen::Matrix3d dR = T_true.linear().transpose() * s.T_tracker_scanner.linear();
      e.angle_deg = Eigen::AngleAxisd(dR).angle() * 180.0 / M_PI;
      e.at_standoff_mm = (s.T_tracker_scanner * axis - T_true * axis).norm() * 1e3;
      ev.scan_poses.push_back(e);
    }
  }

  // The demonstration as a trainer would score it (a taught path on the twin, or a replay of one).
  std::optional<TrainingScore> training;
  if (have_truth && ls.setup.given_path.empty() && !r.pen.empty() && curve.points.size() >= 2) {
    try {
      training = score_demonstration(r.pen, r.pen_tip_offset, curve);
      training->outcome.present = true;
      training->outcome.failed_stage = r.failed_stage;
      training->outcome.pass = ev.pass;
      if (ev.reconstructed.present) training->outcome.reconstructed_max_mm = ev.reconstructed.max_mm;
      if (ev.executed_corrected.present) {
        training->outcome.executed_corrected_max_mm = ev.executed_corrected.max_mm;
        training->outcome.executed_corrected_mean_mm = ev.executed_corrected.mean_mm;
      }
    } catch (const std::invalid_argument& e) {
      r.warnings.push_back(std::string("no training score: ") + e.what());
    }
    if (opt.training) *opt.training = training;
  }

  phase = "outputs";
  // Said before the outputs are written, so that a failure to write them cannot hide it.
  if (!r.failed_stage.empty() && !(replay_report && !replay_report->diverged.empty()))
    std::cerr << "tracetwin: run stopped in stage '" << r.failed_stage << "': " << r.error << "\n";
  std::vector<std::string> pngs;
  for (std::size_t k = 0; k < r.scans.size(); ++k) {
    const std::string base = "scan" + std::to_string(k);
    write_depth_png16(r.scans[k].frame, out.file(base + "_depth_mm.png"));
    write_depth_preview(r.scans[k].frame, out.file(base + "_preview.png"));
    pngs.push_back(out.file(base + "_preview.png"));
  }
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y/%m/%d %H:%M", std::gmtime(&now));
  for (const auto& [name, run] :
       {std::pair{"TEST", &r.test_run}, std::pair{"FINAL", &r.final_run}}) {
    // A failed run writes no program: nothing that looks runnable is left behind.
    if (run->program.points.empty() || !r.failed_stage.empty()) continue;
    core::RobotProgram p = run->program;
    p.name = std::string("TT_") + name;
    write_file(out.file((p.name + ".JBI")), core::to_jbi(p, date));
    write_file(out.file((p.name + ".csv")), core::to_csv(p));
  }
  // The geometry behind the figures, for a point-cloud viewer (tracker frame). The executed_*
  // files are the twin's true TCP on the runs: only the twin writes them, as the true curves.
  if (!r.cloud.points.empty()) write_ply(out.file("cloud.ply"), r.cloud.points, &r.cloud.normals);
  if (!r.edges.empty()) write_ply(out.file("corner_points.ply"), r.edges);
  // The demonstrated path as the filter smoothed it, and resampled (the path stages' input).
  if (!r.filtered.positions.empty()) write_ply(out.file("filtered.ply"), r.filtered.positions);
  if (!r.resampled.empty()) write_ply(out.file("resampled.ply"), r.resampled);
  if (!r.path_reconstructed.empty()) write_ply(out.file("path_only.ply"), r.path_reconstructed);
  // The path-only reconstruction as registered to the edge points (the fusion's input).
  if (!r.registered.empty()) write_ply(out.file("registered.ply"), r.registered);
  if (!r.reconstructed.empty()) write_ply(out.file("reconstructed.ply"), r.reconstructed);
  for (const auto& [stage, file] : {std::pair{"test run", "executed_initial.ply"},
                                    std::pair{"final run", "executed_corrected.ply"}})
    if (auto it = rec.tcp().find(stage); it != rec.tcp().end() && !it->second.empty())
      write_ply(out.file(file), it->second);
  // The runs as the tracker measured the TCP (what the local correction used).
  if (!r.test_run.measured.empty())
    write_ply(out.file("measured_test_run.ply"), r.test_run.measured);
  if (!r.final_run.measured.empty())
    write_ply(out.file("measured_final_run.ply"), r.final_run.measured);
  if (!curve.points.empty()) write_ply(out.file("true_curve.ply"), curve.points, &curve.normals);
  if (!curve_now.points.empty())  // where the final run had to go (the work may have moved)
    write_ply(out.file("true_curve_final.ply"), curve_now.points, &curve_now.normals);
  write_file(out.file("report.json"),
             report_text(report_json(ls, r, ev, ls.expect, replay_report, training, wall_seconds)));
  ReportContext context;
  context.depth_previews = pngs;
  context.date = date;
  context.command = run_command(ls, opt);
  for (const auto* run : {&r.final_run, &r.test_run})
    if (context.program.empty() && !run->program.points.empty() && r.failed_stage.empty()) {
      core::RobotProgram p = run->program;
      p.name = run == &r.final_run ? "TT_FINAL" : "TT_TEST";
      context.program = core::to_jbi(p, date);
    }
  if (world) context.meshes = workpiece_meshes(world);
  std::set<std::string> outputs = out.names();  // what the run wrote, and the page itself
  outputs.insert("report.html");
  context.outputs.assign(outputs.begin(), outputs.end());
  write_file(out.file("report.html"), report_html(ls, r, ev, curve, rec, context, training));
  out.commit();
  for (const auto& w : r.warnings) std::cerr << "tracetwin: warning: " << w << "\n";
  for (const auto& t : ev.timing) std::cerr << "tracetwin: timing: " << t << "\n";
  std::cerr << "tracetwin: report written to " << out.dir() << "/report.json and report.html\n";
  if (replay_report && !replay_report->diverged.empty()) {
    std::string stages;
    for (const auto& st : replay_report->not_replayed) stages += (stages.empty() ? "" : ", ") + st;
    std::cerr << "tracetwin: replayed with new parameters up to stage '" << r.failed_stage
              << "'; not replayed (the run would move or ask the devices otherwise than "
                 "recorded): "
              << stages << "\ntracetwin: " << r.error << "\n";
    for (const auto& m : ev.misses) std::cerr << "tracetwin: expectation missed: " << m << "\n";
    std::cerr << "tracetwin: FAIL (a partial replay: reconstructed max "
              << short_number(ev.reconstructed.max_mm) << " mm, compute "
              << short_number(r.compute_seconds) << " s)\n";
    return 1;
  }
  if (!r.failed_stage.empty()) return 2;
  for (const auto& m : ev.misses) std::cerr << "tracetwin: expectation missed: " << m << "\n";
  if (!have_truth) {
    std::cerr << "tracetwin: " << (ev.pass ? "pass" : "FAIL")
              << " (no ground truth on real devices; self-consistency corrected max "
              << short_number(ev.self_corrected.max_mm) << " mm / mean "
              << short_number(ev.self_corrected.mean_mm) << " mm, compute "
              << short_number(r.compute_seconds) << " s)\n";
    return ev.pass ? 0 : 1;
  }
  std::cerr << "tracetwin: " << (ev.pass ? "pass" : "FAIL") << " (reconstructed max "
            << short_number(ev.reconstructed.max_mm) << " mm, executed corrected max "
            << short_number(ev.executed_corrected.max_mm) << " mm / mean "
            << short_number(ev.executed_corrected.mean_mm) << " mm, orientation mean "
            << short_number(ev.orientation_mean_deg) << " deg, compute "
            << short_number(r.compute_seconds) << " s)\n";
  return ev.pass ? 0 : 1;
}
}  // namespace

int run_scenario(const LoadedScenario& ls, const std::string& out_dir, const RunOptions& opt) {
  std::string phase = "outputs";
  std::string error;
  try {
    OutputFolder out(out_dir);
    try {
      return run_and_write(ls, out, opt, phase);
    } catch (const std::exception& e) {
      error = e.what();
    }
    // Whatever was staged goes; the report says where the run stopped and why.
    out.discard();
    core::PipelineResult failed;
    failed.failed_stage = phase;
    failed.error = error;
    Evaluation ev;
    ev.pass = false;
    write_file(out.file("report.json"), report_text(report_json(ls, failed, ev, ls.expect)));
    out.commit();
  } catch (const std::exception& e) {
    if (error.empty())
      error = e.what();
    else
      error += "; and the report could not be written: " + std::string(e.what());
  }
  std::cerr << "tracetwin: run stopped (" << phase << "): " << error << "\n";
  return 2;
}

}  // namespace tracetwin::tools
