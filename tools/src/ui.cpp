#include "ui.hpp"

#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <sqlite3.h>

#include "live_coach.hpp"
#include "output_folder.hpp"
#include "run.hpp"
#include "tracetwin/core/pipeline.hpp"
#include "tracetwin/sim/ground_truth.hpp"
#include "tracetwin/sim/scene_geometry.hpp"
#include "tracetwin/sim/world.hpp"
#include "training_score.hpp"
#include "ui_server.hpp"
#include "wiring.hpp"

#ifndef TRACETWIN_UI_DIR
#define TRACETWIN_UI_DIR ""
#endif

namespace tracetwin::tools {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// The guided run's steps (thesis §9.2's order), each the pipeline stages it starts. A step
// whose stages the setup does not run (a calibration given by file) is never asked for.
struct Step {
  const char* id;
  const char* label;
  std::vector<std::string> stages;
};
const std::vector<Step>& steps() {
  static const std::vector<Step> s{
      {"calibrate",
       "Calibrate the cell",
       {"connect robot", "robot calibration", "tool calibration", "scanner calibration",
        "pen calibration", "given path"}},
      {"teach", "Teach the path", {"teach", "filter", "segment", "reconstruct path"}},
      {"scan", "Scan the workpiece", {"scan planning", "scan", "scan merge", "cloud", "added views"}},
      {"fuse", "Register and fuse", {"registration", "reconstruct", "target frames"}},
      {"program", "Make the program", {"program"}},
      {"test", "Test run", {"test run"}},
      {"correct", "Correct locally", {"local correction"}},
      {"final", "Final run", {"final run"}},
  };
  return s;
}
std::string step_of(const std::string& stage) {
  for (const auto& s : steps())
    for (const auto& st : s.stages)
      if (st == stage) return s.id;
  return {};
}

double r2(double mm) { return std::round(mm * 100.0) / 100.0; }  // 0.01 mm
json pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  auto r5 = [](double v) { return std::round(v * 1e5) / 1e5; };
  return {r2(T.translation().x() * 1e3), r2(T.translation().y() * 1e3),
          r2(T.translation().z() * 1e3), r5(q.w()), r5(q.x()), r5(q.y()), r5(q.z())};
}
// Points as one flat array [x0, y0, z0, x1, ...] in mm, at most `max` of them (evenly picked).
json flat_mm(const core::Points& pts, const Eigen::Isometry3d& T, std::size_t max = 20000) {
  json a = json::array();
  const std::size_t step = pts.size() > max ? (pts.size() + max - 1) / max : 1;
  for (std::size_t i = 0; i < pts.size(); i += step) {
    const Eigen::Vector3d p = T * pts[i];
    a.push_back(r2(p.x() * 1e3));
    a.push_back(r2(p.y() * 1e3));
    a.push_back(r2(p.z() * 1e3));
  }
  return a;
}

bool plain_name(const std::string& s) {
  static const std::regex re("[A-Za-z0-9_-]{1,40}");
  return std::regex_match(s, re);
}

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return b;
}

// The trainees' attempts (SQLite), one row per scored attempt.
class AttemptDb {
 public:
  explicit AttemptDb(const std::string& file) {
    if (!fs::path(file).parent_path().empty()) fs::create_directories(fs::path(file).parent_path());
    if (sqlite3_open(file.c_str(), &db_) != SQLITE_OK)
      throw std::runtime_error("ui: cannot open the attempts database " + file);
    exec(
        "CREATE TABLE IF NOT EXISTS attempts (id INTEGER PRIMARY KEY, trainee TEXT NOT NULL, "
        "scenario TEXT NOT NULL, seed INTEGER NOT NULL, settings TEXT NOT NULL, score REAL NOT "
        "NULL, deviation_max_mm REAL, deviation_mean_mm REAL, outcome_pass INTEGER, "
        "score_json TEXT NOT NULL, report_dir TEXT NOT NULL, finished_at TEXT NOT NULL);"
        "CREATE INDEX IF NOT EXISTS attempts_trainee ON attempts (trainee, scenario);");
  }
  ~AttemptDb() { sqlite3_close(db_); }
  AttemptDb(const AttemptDb&) = delete;
  AttemptDb& operator=(const AttemptDb&) = delete;

  int count(const std::string& trainee, const std::string& scenario) {
    sqlite3_stmt* st = prepare("SELECT count(*) FROM attempts WHERE trainee = ? AND scenario = ?");
    sqlite3_bind_text(st, 1, trainee.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, scenario.c_str(), -1, SQLITE_TRANSIENT);
    const int n = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : 0;
    sqlite3_finalize(st);
    return n;
  }
  void add(const std::string& trainee, const std::string& scenario, std::uint64_t seed,
           const json& settings, const TrainingScore& s, const std::string& dir) {
    sqlite3_stmt* st = prepare(
        "INSERT INTO attempts (trainee, scenario, seed, settings, score, deviation_max_mm, "
        "deviation_mean_mm, outcome_pass, score_json, report_dir, finished_at) VALUES "
        "(?,?,?,?,?,?,?,?,?,?,?)");
    const std::string set = settings.dump(), js = training_json(s, false).dump(), at = now_utc();
    sqlite3_bind_text(st, 1, trainee.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, scenario.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 3, static_cast<sqlite3_int64>(seed));
    sqlite3_bind_text(st, 4, set.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, 5, s.score);
    sqlite3_bind_double(st, 6, s.deviation_max_mm);
    sqlite3_bind_double(st, 7, s.deviation_mean_mm);
    sqlite3_bind_int(st, 8, s.outcome.pass ? 1 : 0);
    sqlite3_bind_text(st, 9, js.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 10, dir.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 11, at.c_str(), -1, SQLITE_TRANSIENT);
    const int rc = sqlite3_step(st);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE)
      throw std::runtime_error(std::string("ui: storing the attempt: ") + sqlite3_errmsg(db_));
  }
  json list(const std::string& trainee, const std::string& scenario) {
    sqlite3_stmt* st = prepare(
        "SELECT id, seed, settings, score, deviation_max_mm, deviation_mean_mm, outcome_pass, "
        "report_dir, finished_at FROM attempts WHERE trainee = ? AND scenario = ? ORDER BY id");
    sqlite3_bind_text(st, 1, trainee.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, scenario.c_str(), -1, SQLITE_TRANSIENT);
    json a = json::array();
    int n = 0;
    while (sqlite3_step(st) == SQLITE_ROW) {
      auto text = [&](int c) {
        const auto* t = sqlite3_column_text(st, c);
        return std::string(t ? reinterpret_cast<const char*>(t) : "");
      };
      a.push_back({{"attempt", ++n},
                   {"seed", sqlite3_column_int64(st, 1)},
                   {"settings", json::parse(text(2), nullptr, false)},
                   {"score", sqlite3_column_double(st, 3)},
                   {"deviation_max_mm", sqlite3_column_double(st, 4)},
                   {"deviation_mean_mm", sqlite3_column_double(st, 5)},
                   {"pass", sqlite3_column_int(st, 6) != 0},
                   {"report", text(7)},
                   {"finished_at", text(8)}});
    }
    sqlite3_finalize(st);
    return a;
  }

 private:
  void exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string m = err ? err : "unknown";
      sqlite3_free(err);
      throw std::runtime_error("ui: attempts database: " + m);
    }
  }
  sqlite3_stmt* prepare(const char* sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &st, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("ui: attempts database: ") + sqlite3_errmsg(db_));
    return st;
  }
  sqlite3* db_ = nullptr;
};

// The UI closed while the run waited on the page: the run stops with this.
struct UiClosed : std::runtime_error {
  UiClosed() : std::runtime_error("the ui was closed") {}
};

// A tracker that passes every call through and shows the pen's tip as the tracker sees it.
class LiveTracker : public hal::Tracker {
 public:
  LiveTracker(std::unique_ptr<hal::Tracker> inner, std::function<void(const hal::TrackerFrame&)> f)
      : inner_(std::move(inner)), on_frame_(std::move(f)) {}
  std::vector<std::string> body_names() const override { return inner_->body_names(); }
  double rate_hz() const override { return inner_->rate_hz(); }
  hal::TrackerFrame next_frame() override {
    hal::TrackerFrame f = inner_->next_frame();
    on_frame_(f);
    return f;
  }
  hal::RigidBodySample measure(const std::string& body, double duration_s) override {
    return inner_->measure(body, duration_s);
  }
  void start_recording() override { inner_->start_recording(); }
  void stop_recording() override { inner_->stop_recording(); }

 private:
  std::unique_ptr<hal::Tracker> inner_;
  std::function<void(const hal::TrackerFrame&)> on_frame_;
};

class UiApp : public core::PipelineObserver {
 public:
  explicit UiApp(const UiOptions& o) : o_(o), registry_(make_registry()) {
    base_ = load_and_validate(o.scenario, o.overrides, registry_);
    if (o.train && !base_.twin)
      throw std::invalid_argument("ui --train: " + o.scenario +
                                  " is not a twin scenario: a score needs the task's truth");
    if (o.train && !base_.setup.given_path.empty())
      throw std::invalid_argument("ui --train: " + o.scenario +
                                  " executes a given path: there is no demonstration to train");
    if (!plain_name(o.trainee))
      throw std::invalid_argument("ui --trainee '" + o.trainee +
                                  "': 1-40 letters, digits, '_' or '-'");
    out_ = o.out_dir.empty() ? "out/" + base_.scenario.name + (o.train ? "_train" : "_ui")
                             : o.out_dir;
    fs::create_directories(out_);
    tip_ = base_.setup.pen_tip_offset.value_or(Eigen::Vector3d::Zero());
    have_tip_ = base_.setup.pen_tip_offset.has_value();
    if (o.train) db_ = std::make_unique<AttemptDb>(o.db.empty() ? out_ + "/training.sqlite" : o.db);
  }

  const std::string& out_dir() const { return out_; }
  void attach(UiServer* s) { server_ = s; }

  // --- from the server's thread ---
  void opened(int client) {
    std::lock_guard<std::mutex> l(m_);
    server_->send(client, hello(client).dump());
    for (const auto& k : order_) server_->send(client, history_.at(k));
    if (!trace_.empty()) server_->send(client, json{{"type", "trace"}, {"points", trace_}}.dump());
  }
  void closed(int client) {
    std::lock_guard<std::mutex> l(m_);
    if (driver_ == client) driver_ = -1;
  }
  void message(int client, const std::string& text, bool is_text) {
    if (!is_text) return error(client, "binary messages are not understood: send JSON text");
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object())
      return error(client, "not a JSON object: " + text.substr(0, 80));
    if (!j.contains("cmd") || !j["cmd"].is_string())
      return error(client, "a message needs \"cmd\" (a string)");
    const std::string cmd = j["cmd"];
    std::unique_lock<std::mutex> l(m_);
    if (busy_ && driver_ != -1 && driver_ != client)
      return error(client, "another page drives this run: this page observes", l);
    if (cmd == "step") {
      if (o_.train) return error(client, "training takes attempts, not steps", l);
      if (!j.contains("step") || !j["step"].is_string())
        return error(client, "step needs \"step\" (a step's id)", l);
      const std::string want = j["step"];
      if (step_of_id(want) < 0) return error(client, "unknown step '" + want + "'", l);
      if (gate_.empty())
        return error(client, "step '" + want + "' cannot start now: " +
                                 (review_.empty() ? "a step is running" : "review first"), l);
      if (want != gate_)
        return error(client, "step '" + want + "' is not next: next is '" + gate_ + "'", l);
      driver_ = client;
      go_ = true;
      cv_.notify_all();
    } else if (cmd == "accept" || cmd == "redo") {
      if (review_.empty()) return error(client, "nothing to review now", l);
      driver_ = client;
      answer_ = cmd == "accept" ? 1 : 2;
      cv_.notify_all();
    } else if (cmd == "retry" || cmd == "abort") {
      if (retry_.empty()) return error(client, "no failed step to retry now", l);
      driver_ = client;
      answer_ = cmd == "retry" ? 1 : 2;
      cv_.notify_all();
    } else if (cmd == "restart") {
      if (o_.train) return error(client, "training takes attempts: send attempt", l);
      if (busy_) return error(client, "a run is in progress", l);
      driver_ = client;
      start_guided_locked();
    } else if (cmd == "stop_take") {
      if (!in_take_) return error(client, "no take is being recorded now", l);
      driver_ = client;
      if (!person_demonstrates(base_.scenario)) {
        take_stop_ = true;  // the twin's operator puts the pen down
        return;
      }
      // The tracking system stops the take (Motive's StopRecording); under the lock, so that
      // the run cannot end and take its tracker away meanwhile.
      try {
        live_->stop_recording();
      } catch (const std::exception& e) {
        return error(client, std::string("stop_take: ") + e.what(), l);
      }
    } else if (cmd == "attempt") {
      if (!o_.train) return error(client, "attempts are for --train; this is a guided run", l);
      if (busy_) return error(client, "an attempt is in progress", l);
      std::vector<std::string> extra;
      json settings = json::object();
      for (const char* k : {"lateral_rms_mm", "speed_mm_s", "tilt_deg", "pause_rate_hz"}) {
        if (!j.contains(k)) continue;
        if (person_demonstrates(base_.scenario))
          return error(client,
                       std::string("attempt: ") + k +
                           " sets the simulated hand; here a person demonstrates at the real "
                           "tracker",
                       l);
        if (!j[k].is_number())
          return error(client, std::string("attempt: ") + k + " must be a number", l);
        const double v = j[k];
        std::ostringstream a;
        a.precision(10);
        a << "operator." << k << "=" << v;
        extra.push_back(a.str());
        settings[k] = v;
      }
      driver_ = client;
      start_attempt_locked(extra, settings);
    } else {
      return error(
          client,
          "unknown command '" + cmd +
              "' (expected step, accept, redo, retry, abort, restart, attempt or stop_take)",
          l);
    }
  }

  void quit() {
    std::lock_guard<std::mutex> l(m_);
    quitting_ = true;
    cv_.notify_all();
  }
  void join() {
    if (worker_.joinable()) worker_.join();
  }
  // A guided run waits for its first step as soon as the page can ask for it.
  void begin() {
    if (o_.train) return;
    std::lock_guard<std::mutex> l(m_);
    start_guided_locked();
  }

  // --- from the run's thread (PipelineObserver) ---
  void stage_started(const std::string& stage) override {
    std::unique_lock<std::mutex> l(m_);
    if (quitting_) throw UiClosed();  // an attempt or a run between its gates
    const std::string step = step_of(stage);
    if (!o_.train && !step.empty() && step != step_) {
      if (!step_.empty()) publish_locked("step:" + step_, step_msg(step_, "done"));
      step_ = step;
      gate_ = step;
      go_ = false;
      publish_locked("step:" + step, step_msg(step, "waiting"));
      cv_.wait(l, [&] { return go_ || quitting_; });
      gate_.clear();
      if (quitting_) throw UiClosed();
      publish_locked("step:" + step, step_msg(step, "running"));
    }
    stage_ = stage;
    in_take_ = stage == "teach" || stage == "pen calibration";
    if (in_take_) take_stop_ = false;
    paced_ = o_.speed > 0.0 && in_take_;
    pace_wall0_ = std::chrono::steady_clock::now();
    pace_sim0_ = -1.0;
    if (stage == "teach") {
      trace_.clear();
      teaching_ = true;
      coach_.emplace();
    }
    server_->broadcast(json{{"type", "stage"}, {"stage", stage}, {"state", "started"}}.dump());
  }
  void stage_finished(const std::string& stage, double seconds) override {
    std::lock_guard<std::mutex> l(m_);
    flush_trace_locked();
    teaching_ = paced_ = in_take_ = false;
    server_->broadcast(
        json{{"type", "stage"}, {"stage", stage}, {"state", "finished"}, {"seconds", seconds}}.dump());
  }
  void stage_failed(const std::string& stage) override {
    std::lock_guard<std::mutex> l(m_);
    teaching_ = paced_ = in_take_ = false;
    server_->broadcast(json{{"type", "stage"}, {"stage", stage}, {"state", "failed"}}.dump());
  }
  void stage_result(const std::string& stage, const core::PipelineResult& r) override {
    std::lock_guard<std::mutex> l(m_);
    if (stage == "pen calibration") tip_ = r.pen_tip_offset, have_tip_ = true;
    json fig = json::object();
    auto data = [&](const std::string& what, const core::Points& p, std::size_t max = 20000) {
      publish_locked("data:" + what,
                     json{{"type", "data"}, {"what", what}, {"points", flat_mm(p, T_view_tracker_, max)}}
                         .dump());
    };
    if (stage == "robot calibration") fig["robot_rms_mm"] = r.robot_calibration.rms_position_m * 1e3;
    if (stage == "tool calibration" && r.tool_calibration)
      fig["tool_rms_mm"] = r.tool_calibration->rms_residual_m * 1e3;
    if (stage == "scanner calibration" && r.scanner_calibration)
      fig["scanner_rms_mm"] = r.scanner_calibration->rms_m * 1e3;
    if (stage == "pen calibration" && r.pen_calibration)
      fig["pen_rms_mm"] = r.pen_calibration->rms_residual_m * 1e3;
    if (stage == "filter") data("filtered", r.filtered.positions);
    if (stage == "reconstruct path") {
      data("path_only", r.path_reconstructed);
      fig["segments"] = r.segments.size();
    }
    if (stage == "cloud") {
      data("cloud", r.cloud.points, 20000);
      data("edges", r.edges);
      fig["cloud_points"] = r.cloud.points.size();
      fig["scans"] = r.scans.size();
    }
    if (stage == "registration") {
      data("registered", r.registered);
      fig["registration"] = r.registration_method;
      fig["registration_accepted"] = r.registration_accepted;
      fig["registration_rms_mm"] = r.registration.rms_m * 1e3;
      fig["registration_move_mm"] = r.registration_move_m * 1e3;
      fig["fusion"] = r.fusion;
    }
    if (stage == "reconstruct") data("reconstructed", r.reconstructed);
    if (stage == "target frames") {
      core::Points tips, axes;
      for (const auto& T : r.targets) {
        tips.push_back(T.translation());
        axes.push_back(T.translation() - 0.02 * T.linear().col(2));  // 20 mm up the tool
      }
      data("targets", tips, 5000);
      data("target_axes", axes, 5000);
      fig["targets"] = r.targets.size();
    }
    if (stage == "program") {
      fig["joint_margin_deg"] = r.joint_margin_rad * 180.0 / M_PI;
      fig["tool_spin_deg"] = r.tool_spin_deg;
    }
    if (stage == "test run") data("test_run", r.test_run.measured);
    if (stage == "final run") data("final_run", r.final_run.measured);
    if (stage == "local correction") {
      double c = 0.0;
      for (const auto& T : r.corrections) c = std::max(c, T.translation().norm());
      fig["correction_max_mm"] = c * 1e3;
    }
    json warnings = json::array();
    for (std::size_t i = warnings_seen_; i < r.warnings.size(); ++i) warnings.push_back(r.warnings[i]);
    warnings_seen_ = r.warnings.size();
    server_->broadcast(json{{"type", "result"},
                            {"stage", stage},
                            {"step", step_of(stage)},
                            {"figures", fig},
                            {"warnings", warnings}}
                           .dump());
  }
  bool accept(const std::string& what, const core::PipelineResult& r) override {
    if (o_.train) return true;
    json m = step_msg(step_, "review");
    m["review"] = what;
    m["segments"] = r.segments.size();
    if (ask(review_, what, m) == 1) return true;
    // Taken again: the page waits on teach once more.
    std::lock_guard<std::mutex> l(m_);
    publish_locked("step:" + step_, step_msg(step_, "redo"));
    step_.clear();
    return false;
  }
  bool retry(const std::string& stage, const std::string& error) override {
    if (o_.train) return false;
    json m = step_msg(step_, "failed");
    m["stage"] = stage;
    m["error"] = error;
    m["can_retry"] = true;
    if (ask(retry_, stage, m) != 1) return false;
    std::lock_guard<std::mutex> l(m_);
    publish_locked("step:" + step_, step_msg(step_, "running"));
    return true;
  }

 private:
  json hello(int client) const {
    json s = json::array();
    for (const auto& st : steps()) s.push_back({{"id", st.id}, {"label", st.label}});
    return {{"type", "hello"},
            {"client", client},
            {"scenario", base_.scenario.name},
            {"mode", o_.train ? "train" : "guided"},
            {"trainee", o_.train ? json(o_.trainee) : json(nullptr)},
            {"demonstration", person_demonstrates(base_.scenario) ? "person" : "twin"},
            {"cell", base_.twin ? "twin" : "real"},
            {"steps", s},
            {"operator",
             {{"lateral_rms_mm", base_.operator_settings.lateral_rms_m * 1e3},
              {"speed_mm_s", base_.operator_settings.speed_m_s * 1e3}}},
            {"busy", busy_}};
  }
  json step_msg(const std::string& step, const std::string& state) const {
    return {{"type", "step"}, {"step", step}, {"state", state}};
  }
  int step_of_id(const std::string& id) const {
    for (std::size_t i = 0; i < steps().size(); ++i)
      if (steps()[i].id == id) return static_cast<int>(i);
    return -1;
  }
  void error(int client, const std::string& text) {
    server_->send(client, json{{"type", "error"}, {"message", text}}.dump());
  }
  void error(int client, const std::string& text, std::unique_lock<std::mutex>& l) {
    l.unlock();
    error(client, text);
  }
  // Shows `m` to every page and waits for the driving page's answer (1: accept / retry, 2:
  // redo / abort); `pending` names what is asked meanwhile (the commands check it).
  int ask(std::string& pending, const std::string& what, const json& m) {
    std::unique_lock<std::mutex> l(m_);
    pending = what;
    answer_ = 0;
    publish_locked("step:" + step_, m);
    cv_.wait(l, [&] { return answer_ != 0 || quitting_; });
    pending.clear();
    if (quitting_) throw UiClosed();
    return answer_;
  }
  // Kept for pages that join later (the latest message of each key), and sent to all.
  void publish_locked(const std::string& key, const json& msg) { publish_locked(key, msg.dump()); }
  void publish_locked(const std::string& key, const std::string& msg) {
    if (!history_.count(key)) order_.push_back(key);
    history_[key] = msg;
    server_->broadcast(msg);
  }
  void clear_history_locked() {
    history_.clear();
    order_.clear();
    trace_.clear();
    step_.clear();
    warnings_seen_ = 0;
  }

  // The twin's world: the scene once, then live frames (wall-time decimated) and the pace.
  void hook_world(const std::shared_ptr<sim::World>& world, const sim::TaskCurve& task) {
    std::lock_guard<std::mutex> l(m_);
    task_ = task;
    task_arc_ = task_arc_lengths(task_);
    const Eigen::Isometry3d T_tracker_world = sim::GroundTruth(world).T_tracker_world();
    T_view_tracker_ = T_tracker_world.inverse();  // the view is the world frame (z up)
    tip_ = base_.setup.pen_tip_offset.value_or(Eigen::Vector3d::Zero());
    have_tip_ = base_.setup.pen_tip_offset.has_value();
    json geoms = json::array();
    bodies_.clear();
    for (const auto& g : sim::scene_geometry(*world)) {
      json j = {{"type", g.type},
                {"body", g.body},
                {"body_name", g.body_name},
                {"size", {g.size.x() * 1e3, g.size.y() * 1e3, g.size.z() * 1e3}},
                {"pose", pose_json(g.T_body_geom)},
                {"rgba", g.rgba}};
      if (g.type == "mesh") {
        json v = json::array();
        for (float x : g.vertices) v.push_back(std::round(x * 1e5) / 100.0);
        j["vertices"] = v;
        j["faces"] = g.faces;
      }
      geoms.push_back(j);
      if (g.body > 0 && std::find(bodies_.begin(), bodies_.end(), g.body) == bodies_.end())
        bodies_.push_back(g.body);
    }
    publish_locked("scene", json{{"type", "scene"},
                                 {"geoms", geoms},
                                 {"bodies", frame_bodies(*world)},
                                 {"task", flat_mm(task.points, T_view_tracker_, 5000)}}
                                .dump());
    last_frame_ = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    world->add_hook([this](sim::World& w) { on_physics(w); });
  }
  json frame_bodies(const sim::World& w) const {
    json b = json::array();
    for (int id : bodies_) {
      json p = pose_json(w.body_pose(id));
      p.insert(p.begin(), id);
      b.push_back(p);
    }
    return b;
  }
  void on_physics(sim::World& w) {
    std::unique_lock<std::mutex> l(m_);
    const auto now = std::chrono::steady_clock::now();
    if (frame_due_locked(now)) {
      server_->broadcast(json{{"type", "frame"},
                              {"t", std::round(w.time() * 1e3) / 1e3},
                              {"stage", stage_},
                              {"bodies", frame_bodies(w)}}
                             .dump(),
                         true);
      if (now - last_trace_ >= kTracePeriod) flush_trace_locked();
    }
    if (paced_) {
      if (pace_sim0_ < 0.0) {
        pace_sim0_ = w.time();
        pace_wall0_ = now;
      }
      const auto due = pace_wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                         std::chrono::duration<double>((w.time() - pace_sim0_) /
                                                                       o_.speed));
      l.unlock();
      if (due > now) std::this_thread::sleep_until(due);
    }
  }
  void on_tracker_frame(const hal::TrackerFrame& f) {
    std::lock_guard<std::mutex> l(m_);
    if (!base_.twin) real_cell_frame(f);
    if (!teaching_ || !have_tip_) return;
    for (const auto& b : f.bodies) {
      if (b.name != base_.setup.pen_body || !b.valid) continue;
      const Eigen::Vector3d tip = b.pose * tip_;
      const Eigen::Vector3d v = T_view_tracker_ * tip;
      const bool truth = task_.points.size() >= 2;  // none on a real cell: the trace uncoloured
      const TaskPlace at = truth ? place_on_task(task_, task_arc_, tip) : TaskPlace{};
      pending_.push_back({r2(v.x() * 1e3), r2(v.y() * 1e3), r2(v.z() * 1e3),
                          truth ? json(r2(at.distance_m * 1e3)) : json(nullptr)});
      if (truth && coach_)
        if (auto hint = coach_->sample(f.time_s, tip, at))
          server_->broadcast(json{{"type", "coach"}, {"t", r2(f.time_s)}, {"text", *hint}}.dump());
    }
  }
  // A real cell has no world to draw: the tracked bodies as the tracker sees them (tracker
  // frame, wall-time decimated as the twin's frames are), and the trace flushed from here.
  void real_cell_frame(const hal::TrackerFrame& f) {
    const auto now = std::chrono::steady_clock::now();
    if (!frame_due_locked(now)) return;
    json bodies = json::array();
    for (const auto& b : f.bodies) {
      json p = b.valid ? pose_json(T_view_tracker_ * b.pose) : json::array();
      p.insert(p.begin(), b.name);
      bodies.push_back(p);
    }
    server_->broadcast(json{{"type", "tracked"}, {"t", r2(f.time_s)}, {"bodies", bodies}}.dump(),
                       true);
    if (now - last_trace_ >= kTracePeriod) flush_trace_locked();
  }
  // The live view's frames: about 30 a second of wall time, whatever the run's own rate; the
  // trace's points go out in batches every 100 ms.
  static constexpr std::chrono::milliseconds kFramePeriod{33}, kTracePeriod{100};
  bool frame_due_locked(std::chrono::steady_clock::time_point now) {
    if (now - last_frame_ < kFramePeriod) return false;
    last_frame_ = now;
    return true;
  }
  void flush_trace_locked() {
    last_trace_ = std::chrono::steady_clock::now();
    if (pending_.empty()) return;
    for (auto& p : pending_) trace_.push_back(p);
    server_->broadcast(json{{"type", "trace"}, {"points", pending_}}.dump());
    pending_ = json::array();
  }

  RunOptions run_options() {
    RunOptions opt;
    opt.progress = false;
    opt.observer = this;
    opt.on_devices = [this](std::shared_ptr<sim::World> w, const sim::TaskCurve& c) {
      hook_world(w, c);
    };
    opt.wrap.tracker = [this](std::unique_ptr<hal::Tracker> t) -> std::unique_ptr<hal::Tracker> {
      auto live = std::make_unique<LiveTracker>(
          std::move(t), [this](const hal::TrackerFrame& f) { on_tracker_frame(f); });
      live_ = live.get();
      return live;
    };
    opt.take_stopped = [this] { return take_stop_.load(); };
    return opt;
  }

  void start_guided_locked() {
    if (worker_.joinable()) worker_.join();  // the last run has ended (busy_ is false)
    clear_history_locked();
    busy_ = true;
    server_->broadcast(json{{"type", "run"}, {"state", "started"}}.dump());
    worker_ = std::thread([this] {
      int rc = 2;
      try {
        remove_previous_outputs(out_);
        rc = run_scenario(base_, out_, run_options());
      } catch (const std::exception& e) {
        std::cerr << "tracetwin: ui: " << e.what() << "\n";
      }
      finish_run(rc, out_, "report.json");
    });
  }
  void start_attempt_locked(const std::vector<std::string>& extra, const json& settings) {
    if (worker_.joinable()) worker_.join();
    clear_history_locked();
    busy_ = true;
    server_->broadcast(json{{"type", "run"}, {"state", "started"}}.dump());
    worker_ = std::thread([this, extra, settings] {
      int rc = 2;
      std::string rel;
      try {
        const int n = db_->count(o_.trainee, base_.scenario.name) + 1;
        std::vector<std::string> ov = o_.overrides;
        ov.insert(ov.end(), extra.begin(), extra.end());
        const std::uint64_t seed = base_.scenario.seed + static_cast<std::uint64_t>(n) - 1;
        ov.push_back("seed=" + std::to_string(seed));
        const LoadedScenario ls = load_and_validate(o_.scenario, ov, registry_);
        rel = o_.trainee + "/attempt_" + std::to_string(n);
        const std::string dir = out_ + "/" + rel;
        remove_previous_outputs(dir);
        std::optional<TrainingScore> score;
        RunOptions opt = run_options();
        opt.training = &score;
        rc = run_scenario(ls, dir, opt);
        if (score) {
          db_->add(o_.trainee, base_.scenario.name, seed, settings, *score,
                   fs::absolute(dir).string());
          json s = training_json(*score, true);
          s["type"] = "score";
          s["attempt"] = n;
          s["seed"] = seed;
          std::lock_guard<std::mutex> l(m_);
          publish_locked("score", s.dump());
        } else {
          std::lock_guard<std::mutex> l(m_);
          publish_locked("score", json{{"type", "score"}, {"score", nullptr},
                                       {"error", "nothing to score: the run stopped before or in "
                                                 "the teach stage"}}
                                      .dump());
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(m_);
        publish_locked("score", json{{"type", "score"}, {"score", nullptr}, {"error", e.what()}}.dump());
      }
      finish_run(rc, out_ + "/" + rel, rel.empty() ? "" : rel + "/report.json");
    });
  }
  void finish_run(int rc, const std::string& dir, const std::string& rel_report) {
    json report = nullptr;
    std::ifstream in(dir + "/report.json");
    if (in) report = json::parse(in, nullptr, false);
    std::lock_guard<std::mutex> l(m_);
    if (!step_.empty()) publish_locked("step:" + step_, step_msg(step_, rc == 2 ? "failed" : "done"));
    json m = {{"type", "done"},
              {"exit", rc},
              {"report", report.is_discarded() ? json(nullptr) : report},
              {"report_json", rel_report.empty() ? json(nullptr) : json("/out/" + rel_report)}};
    if (!rel_report.empty()) {
      std::string html = rel_report;
      html.replace(html.size() - 4, 4, "html");
      m["report_html"] = "/out/" + html;
    }
    publish_locked("done", m.dump());
    if (db_) publish_locked("attempts", json{{"type", "attempts"},
                                             {"trainee", o_.trainee},
                                             {"list", db_->list(o_.trainee, base_.scenario.name)}}
                                            .dump());
    busy_ = false;
    driver_ = -1;
  }

  UiOptions o_;
  hal::DeviceRegistry registry_;
  LoadedScenario base_;
  std::string out_;
  std::unique_ptr<AttemptDb> db_;
  UiServer* server_ = nullptr;
  std::thread worker_;

  std::mutex m_;
  std::condition_variable cv_;
  bool busy_ = false, quitting_ = false, go_ = false;
  int driver_ = -1, answer_ = 0;
  std::string step_, gate_, review_, retry_, stage_;
  std::map<std::string, std::string> history_;
  std::vector<std::string> order_;
  json trace_ = json::array(), pending_ = json::array();
  std::size_t warnings_seen_ = 0;

  // Live view (the run's thread, under m_).
  sim::TaskCurve task_;
  Eigen::Isometry3d T_view_tracker_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d tip_ = Eigen::Vector3d::Zero();
  bool have_tip_ = false, teaching_ = false, paced_ = false;
  bool in_take_ = false;                // the pen's pivot or the demonstration is being taken
  std::atomic<bool> take_stop_{false};  // the page asked the twin's operator to stop
  LiveTracker* live_ = nullptr;         // the run's tracker as the page sees it
  std::optional<LiveCoach> coach_;  // hints while the operator demonstrates
  std::vector<double> task_arc_;    // task_'s arc lengths (task_arc_lengths)
  std::vector<int> bodies_;
  std::chrono::steady_clock::time_point last_frame_, last_trace_, pace_wall0_;
  double pace_sim0_ = -1.0;
};

}  // namespace

int run_ui(const UiOptions& o) {
  UiOptions opt = o;
  if (opt.assets_dir.empty()) opt.assets_dir = TRACETWIN_UI_DIR;
  if (!fs::exists(fs::path(opt.assets_dir) / "index.html"))
    throw std::runtime_error("ui: the front end is not in '" + opt.assets_dir +
                             "' (index.html): build tracetwin, or give --assets DIR");
  // SIGINT / SIGTERM end the server; they go to one thread that waits for them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  UiApp app(opt);
  UiServerOptions so;
  so.bind = opt.bind;
  so.port = opt.port;
  so.assets_dir = opt.assets_dir;
  so.out_dir = app.out_dir();
  UiServer server(so, {[&](int c, const std::string& t, bool text) { app.message(c, t, text); },
                       [&](int c) { app.opened(c); }, [&](int c) { app.closed(c); }});
  app.attach(&server);
  const std::string url = "http://" + opt.bind + ":" + std::to_string(server.port()) + "/";
  std::cerr << "tracetwin: ui on " << url << " (" << (opt.train ? "training" : "guided run")
            << ", outputs in " << app.out_dir() << "); Ctrl-C ends it\n";
  if (!opt.ready_file.empty()) {
    const std::string tmp = opt.ready_file + ".tmp";
    std::ofstream(tmp) << url << "\n";
    fs::rename(tmp, opt.ready_file);
  }
  std::thread signals([&] {
    int sig = 0;
    sigwait(&set, &sig);
    app.quit();
    server.stop();
  });
  app.begin();
  server.run();
  app.quit();
  app.join();
  pthread_kill(signals.native_handle(), SIGTERM);
  signals.join();
  return 0;
}

}  // namespace tracetwin::tools
