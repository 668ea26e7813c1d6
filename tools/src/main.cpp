// The tracetwin command line. Only tools/ prints; libraries return values or throw.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dump.hpp"
#include "emulators.hpp"
#include "generate.hpp"
#include "json_text.hpp"
#include "output_folder.hpp"
#include "parameters.hpp"
#include "probe.hpp"
#include "recording.hpp"
#include "run.hpp"
#include "training_score.hpp"
#include "sweep.hpp"
#include "sweep_report.hpp"
#include "tune.hpp"
#include "ui.hpp"
#include "wiring.hpp"

#ifndef TRACETWIN_VERSION
#define TRACETWIN_VERSION "unknown"
#endif
#ifndef TRACETWIN_DEFAULT_SCENARIO
#define TRACETWIN_DEFAULT_SCENARIO "scenarios/default.yaml"
#endif

namespace {

constexpr int kExitOk = 0;
constexpr int kExitError = 2;

const char* kUsage = R"(tracetwin — a digital twin for robot programming by demonstration

Usage:
  tracetwin --help | --version
  tracetwin check [SCENARIO] [--set KEY=VALUE ...] [--seed N]
      Validate a scenario or hardware config: prints "ok" (exit 0) or every problem with
      file, line, field and what was expected (exit 2).
  tracetwin run [SCENARIO] [--out DIR] [--seed N] [--set KEY=VALUE ...]
      Run the pipeline headless (teach, filter, segment, scan, fuse, program, test run,
      local correction, final run); progress per stage on stderr; writes DIR/report.json,
      report.html, the programs (.JBI, .csv) and depth PNGs (default DIR out/<scenario>).
      Exit 0: completed within the scenario's expect: bounds; 1: completed, a bound missed;
      2: an error (the report names the stage).
      --record DIR: store every device stream (tracker frames, depth frames, robot commands
      and feedback, in call order) in DIR.
  tracetwin run --replay DIR [--out DIR2] [--set pipeline.KEY=VALUE ...]
      Rerun the pipeline offline on a recording, through the same device interfaces: the
      recorded scenario, the same report figures number for number. With --set (pipeline.*,
      calibration.*, expect.*), the stages rerun on the recorded demonstration and scans as
      far as the devices are asked exactly what the recorded run asked; from the first stage
      that would move the robot (or ask a device) otherwise, nothing is replayed: report.json
      "replay" lists both, and such a partial replay exits 1.
  tracetwin probe robot [SCENARIO] --json
      Measure the simulated robot: absolute accuracy over the table (nominal vs actual
      kinematics), IK success and rate, real-time factor; prints one JSON object.
  tracetwin probe camera [SCENARIO] --json [--out DIR]
      Capture 30 frames of the simulated Kinect over the workpiece: captures per second
      (render + error model), valid fraction, median depth; --out writes the PNGs.
  tracetwin probe tracker [SCENARIO] --json [--seconds S] [--static]
      Run the simulated tracker S seconds (default 5) while the operator demonstrates the
      task (or, with --static, holds the pen still): per body valid fraction, position and
      rotation scatter, outliers (> 5 mm from the truth), real-time factor.
  tracetwin calibrate pen [SCENARIO]
      The operator pivots the pen about its tip; prints the tip offset and the residual.
  tracetwin calibrate robot [SCENARIO] [--poses N] [--out FILE]
      Robot-tracker calibration: N poses (default 20) through the robot and tracker drivers;
      prints T_tracker_base, T_flange_markers and residuals, writes them as YAML
      (default out/<scenario>/robot_calibration.yaml).
  tracetwin calibrate all [SCENARIO] [--out FILE]
      Every calibration the run makes (robot-tracker, tool TCP, scanner hand-eye, pen tip),
      each with its residual, into one file for calibration.file (default
      out/<scenario>/cell_calibration.yaml); in the twin also each one's error.
  tracetwin calibrate scanner [SCENARIO] [--out FILE]
      Hand-eye calibration of the Kinect's mount, as a run makes it (stage "scanner
      calibration"): six views of the work object, the mount that makes them agree; writes
      YAML for calibration.scanner.file (default out/<scenario>/scanner_calibration.yaml),
      prints the fit and, in the twin, the error against the real mount.

  tracetwin serve natnet|motoros|cell [SCENARIO] [--port N] [--speed X] [--seconds S]
                [--natnet-version 3.0|4.0|4.1] [--multicast] [--left-handed] [--ready-file F]
      Emulate the real devices on the scenario's twin over loopback: NatNet (udp --port,
      default 1510; unicast frames from the next port, 1511, as Motive sends them), MotoROS
      (tcp 50240 motion, 50241 state), or both on one world (cell). --speed: simulated
      seconds per wall second (default 1; 0 as fast as possible). Each StartRecording is the
      operator's next take: the pen's pivot calibration first (unless the scenario gives
      calibration.pen.tip_mm), then the demonstration. Runs until killed or --seconds.
  tracetwin dump fakenect [SCENARIO] DIR [--frames N]
      Write the twin's Kinect as a fakenect recording in DIR: the frames the whole pipeline
      captures (its report in DIR/twin), or N frames at the robot's start with --frames.

  tracetwin sweep SPEC.yaml [--jobs N] [--db FILE] [--out DIR] [--shard K/N]
      Run every (scenario, seed, parameter set) of a sweep spec (scenarios, seeds or
      seed_range, and a grid, sets or random draws of --set parameters; see
      scenarios/sweeps/), N at a time, each exactly as `tracetwin run` (its report in
      DIR/<scenario>/s<seed>_<hash>, default out/sweeps/<name>), one row per run in SQLite
      (table runs; default out/sweeps/<name>.sqlite). A run already stored is skipped: after
      a kill, the same command goes on. --shard K/N: only the K-th of N disjoint slices.
      Exit 0 when every run has its row (misses and errors are rows), 2 on a bad spec.
  tracetwin sweep SPEC.yaml --slurm [--array-size N] [--jobs J] [--wait] [--db FILE]
      Submit the sweep to Slurm: an sbatch --array=1-N job (task K runs shard K/N with J
      workers into its own database) and a merge job after it (--dependency=afterok).
      --wait: return when the merge has ended, with its exit status.
  tracetwin sweep merge --db OUT A.sqlite B.sqlite ...
      Every row of the given sweep databases into OUT, each run once.
  tracetwin sweep report DB [--out FILE]
      One HTML page over a sweep (default DB with .html): each metric against each parameter
      varied, pass rate per parameter set, accuracy against compute (Pareto front), the best
      and worst runs linked to their report.html.
  tracetwin tune SPEC.yaml [--jobs N] [--db FILE] [--out DIR]
      Minimise a spec's tune: objective (a percentile of a metric over its runs, plus a
      penalty per missed bound) over its tune: parameters within their ranges with NLopt
      (Sbplx by default), from the defaults; every evaluation a sweep into the same SQLite.
      Prints the gain over the defaults (and on check_seeds / check_replays it did not see)
      and writes DIR/best.yaml (default out/sweeps/<name>) for --overlay.
  tracetwin score [SCENARIO] [--seed N] [--set KEY=VALUE ...] [--json] [--series] [--out DIR]
      Operator training, headless: the scenario's demonstration (the simulated operator,
      operator.* sets its skill) scored against the task's ground truth as a trainer would:
      deviation max / mean along the task, coverage of its start and end, speed and tilt
      steadiness, pauses, hints, and the outcome the pipeline then achieves. Prints the score
      (--json: one JSON object, --series with the per-sample deviation); the run's report in
      DIR (default out/<scenario>_score). Exit 0 when scored, 2 when there was nothing to
      score (an error before or in the teach stage).
  tracetwin ui [SCENARIO] [--port N] [--bind ADDR] [--speed X] [--out DIR] [--set ...]
  tracetwin ui [SCENARIO] --train [--trainee NAME] [--db FILE] [...]
      The cell in a browser (http://127.0.0.1:N/, default port 8080; --bind 0.0.0.0 opens it
      to the network): the twin live (workpiece, robot, tracked bodies, the pen's trace as it
      is drawn, scan cloud, paths, targets). Guided: each step (calibrate, teach, scan, fuse,
      program, test run, correct, final run) started from the page, the demonstrated path
      reviewed (accept or redo); outputs and report.json as `tracetwin run` writes them
      (default out/<scenario>_ui). --train: attempts of the simulated operator at a chosen
      skill, each scored against the task's truth with hints, stored per trainee in SQLite
      (default out/<scenario>_train/training.sqlite) with a progress chart. --speed: simulated
      seconds per wall second while the operator demonstrates (default 1; 0 as fast as
      possible). --ready-file F: written with the address once it listens.
  tracetwin generate [SCENARIO | FAMILY.yaml] --out DIR [--count N] [--seed S] [--dx-mm LO,HI]
                [--dy-mm LO,HI] [--yaw-deg LO,HI] [--size-pct LO,HI]
      A family of N scenarios (default 20) from one: the same cell and task with the work
      object moved across the table by offsets drawn uniformly (default ±100 mm along x,
      ±150 mm along y, any turn about the vertical; seed S, default 1) and, with --size-pct,
      a box or cylinder workpiece resized (each dimension a share drawn in the range), each
      file validated, written into DIR for a sweep over the folder (`scenarios: [DIR]`).
      A family file (`family: NAME`; scenarios/families/) names the base and the ranges, and
      the workpieces and tasks to draw from, the operator's speed and lateral error, and
      reach_margin_deg (a draw whose task the arm does not reach, each joint that far inside
      its limits, or whose work blocks the tool calibration, or with scan_reach: true whose
      face beyond the task's edge no scanner pose within that margin sees, is drawn again, at
      most max_draws times); options given beside it override its fields.
  tracetwin compare A B
      The parameters and metrics in which two runs' report.json (or folders) differ.
  tracetwin params [SCENARIO] [--set ...] [--json | --markdown] [--out FILE]
      Every pipeline.* key with its value (the defaults, or as SCENARIO and --set resolve
      it), its range, unit and meaning; --json as an array, --markdown as docs/parameters.md.

SCENARIO defaults to )" TRACETWIN_DEFAULT_SCENARIO R"(.
--set takes dotted keys, e.g. --set pipeline.resample_mm=1.0; they are validated like the file.
--overlay FILE gives every value of a YAML file of such keys (nested) as --set.
)";

// The usage entries of `command` (its "  tracetwin COMMAND" lines and the indented lines under
// them), or the whole usage for a command it does not list.
std::string command_usage(const std::string& command) {
  std::istringstream in(kUsage);
  std::string line, out;
  bool in_entry = false;
  const std::string head = "  tracetwin " + command;
  while (std::getline(in, line)) {
    if (line.rfind("  tracetwin ", 0) == 0)
      in_entry = line.rfind(head + " ", 0) == 0 || line == head;
    else if (line.rfind("      ", 0) != 0 && line.rfind("                ", 0) != 0)
      in_entry = false;
    if (in_entry) out += line + "\n";
  }
  return out.empty() ? std::string(kUsage) : out;
}

// A numeric option parsed strictly: the whole text a finite number in [lo, hi], or an error
// naming the option.
double number_option(const std::string& option, const std::string& text, double lo, double hi) {
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end || !std::isfinite(v))
    throw std::invalid_argument(option + ": expected a number, got '" + text + "'");
  if (v < lo || v > hi) {
    std::ostringstream m;
    m << option << ": " << text << " is outside [" << lo << ", " << hi << "]";
    throw std::invalid_argument(m.str());
  }
  return v;
}
std::uint64_t integer_option(const std::string& option, const std::string& text, std::uint64_t lo,
                             std::uint64_t hi) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end)
    throw std::invalid_argument(option + ": expected a whole number, got '" + text + "'");
  if (v < lo || v > hi)
    throw std::invalid_argument(option + ": " + text + " is outside [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  return v;
}

struct Args {
  std::string scenario = TRACETWIN_DEFAULT_SCENARIO;
  std::vector<std::string> overrides;
};

// Parses the options shared by scenario commands; throws std::invalid_argument.
Args parse_scenario_args(const std::vector<std::string>& a, std::size_t from) {
  Args out;
  bool have_scenario = false;
  for (std::size_t i = from; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&](const std::string& opt) {
      if (i + 1 >= a.size()) throw std::invalid_argument(opt + " needs a value");
      return a[++i];
    };
    if (s == "--overlay") {
      for (auto& o : tracetwin::hal::overlay_assignments(value(s))) out.overrides.push_back(o);
    } else if (s == "--set") {
      out.overrides.push_back(value(s));
    } else if (s.rfind("--set=", 0) == 0) {
      out.overrides.push_back(s.substr(6));
    } else if (s == "--seed") {
      const std::string seed = value(s);
      integer_option("--seed", seed, 0, std::numeric_limits<std::uint64_t>::max());
      out.overrides.push_back("seed=" + seed);
    } else if (!s.empty() && s[0] == '-') {
      throw std::invalid_argument("unknown option '" + s + "' (see tracetwin --help)");
    } else if (!have_scenario) {
      out.scenario = s;
      have_scenario = true;
    } else {
      throw std::invalid_argument("unexpected argument '" + s + "' (one scenario per command)");
    }
  }
  return out;
}

int cmd_check(const std::vector<std::string>& a) {
  const Args args = parse_scenario_args(a, 2);
  const auto registry = tracetwin::tools::make_registry();
  try {
    tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  } catch (const tracetwin::hal::ConfigError& e) {
    for (const auto& i : e.issues()) std::cout << i.str() << '\n';
    std::cout << e.issues().size() << " problem(s) in " << args.scenario << '\n';
    return kExitError;
  }
  std::cout << "ok\n";
  return kExitOk;
}

int cmd_run(const std::vector<std::string>& a) {
  std::vector<std::string> rest{a[0], a[1]};
  std::string out_dir;
  tracetwin::tools::RunOptions opt;
  for (std::size_t i = 2; i < a.size(); ++i) {
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(a[i] + " needs " + what);
      return a[++i];
    };
    if (a[i] == "--out") {
      out_dir = value("a folder");
    } else if (a[i] == "--record") {
      opt.record_dir = value("a folder");
    } else if (a[i] == "--replay") {
      opt.replay_dir = value("a recording folder");
    } else {
      rest.push_back(a[i]);
    }
  }
  // An earlier run's report and programs go before anything can fail (a bad config, a
  // damaged recording): the folder never shows a verdict this run did not reach.
  if (!out_dir.empty()) tracetwin::tools::remove_previous_outputs(out_dir);
  const auto registry = tracetwin::tools::make_registry();
  if (!opt.replay_dir.empty()) {
    // The recorded run's scenario and overrides, and the replay's own --set of the computing
    // stages' parameters (pipeline.*), the calibrations' (calibration.*) or the bounds
    // (expect.*); what describes the recorded cell, its devices or the seed cannot change.
    for (std::size_t i = 2; i < rest.size(); ++i) {
      std::string assignment;
      if (rest[i] == "--set" && i + 1 < rest.size()) {
        assignment = rest[++i];
      } else if (rest[i].rfind("--set=", 0) == 0) {
        assignment = rest[i].substr(6);
      } else {
        throw std::invalid_argument(
            "run --replay takes the recording's scenario and only --set: no '" + rest[i] + "'");
      }
      const std::string key = assignment.substr(0, assignment.find('='));
      if (!tracetwin::tools::replay_can_set(key))
        throw std::invalid_argument("run --replay --set " + key + ": " +
                                    tracetwin::tools::kReplayKeys);
      opt.replay_overrides.push_back(assignment);
    }
    const auto recorded = tracetwin::tools::read_recorded_run(opt.replay_dir);
    auto overrides = recorded.overrides;
    overrides.insert(overrides.end(), opt.replay_overrides.begin(), opt.replay_overrides.end());
    const auto loaded = tracetwin::tools::load_and_validate(recorded.scenario, overrides, registry);
    if (out_dir.empty()) out_dir = "out/" + loaded.scenario.name + "_replay";
    return tracetwin::tools::run_scenario(loaded, out_dir, opt);
  }
  const Args args = parse_scenario_args(rest, 2);
  tracetwin::tools::LoadedScenario loaded;
  try {
    loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  } catch (const tracetwin::hal::ConfigError&) {
    // The scenario's own output folder must not go on showing an earlier run's verdict.
    const std::string name = tracetwin::hal::scenario_name_of(args.scenario, args.overrides);
    if (out_dir.empty() && !name.empty()) tracetwin::tools::remove_previous_outputs("out/" + name);
    throw;
  }
  if (out_dir.empty()) out_dir = "out/" + loaded.scenario.name;
  return tracetwin::tools::run_scenario(loaded, out_dir, opt);
}

int cmd_ui(const std::vector<std::string>& a) {
  std::vector<std::string> rest{a[0], a[1]};
  tracetwin::tools::UiOptions o;
  for (std::size_t i = 2; i < a.size(); ++i) {
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(a[i] + " needs " + what);
      return a[++i];
    };
    if (a[i] == "--port") {
      o.port = static_cast<int>(integer_option("--port", value("a port"), 0, 65535));
    } else if (a[i] == "--bind") {
      o.bind = value("an address");
    } else if (a[i] == "--train") {
      o.train = true;
    } else if (a[i] == "--trainee") {
      o.trainee = value("a name");
    } else if (a[i] == "--db") {
      o.db = value("a file");
    } else if (a[i] == "--out") {
      o.out_dir = value("a folder");
    } else if (a[i] == "--assets") {
      o.assets_dir = value("a folder");
    } else if (a[i] == "--speed") {
      o.speed = number_option("--speed", value("a number"), 0.0, 1e6);
    } else if (a[i] == "--ready-file") {
      o.ready_file = value("a file");
    } else {
      rest.push_back(a[i]);
    }
  }
  const Args args = parse_scenario_args(rest, 2);
  o.scenario = args.scenario;
  o.overrides = args.overrides;
  return tracetwin::tools::run_ui(o);
}

int cmd_score(const std::vector<std::string>& a) {
  std::vector<std::string> rest{a[0], a[1]};
  std::string out_dir;
  bool json = false, series = false;
  for (std::size_t i = 2; i < a.size(); ++i) {
    if (a[i] == "--json") {
      json = true;
    } else if (a[i] == "--series") {
      series = true;
    } else if (a[i] == "--out") {
      if (i + 1 >= a.size()) throw std::invalid_argument("--out needs a folder");
      out_dir = a[++i];
    } else {
      rest.push_back(a[i]);
    }
  }
  const Args args = parse_scenario_args(rest, 2);
  const auto registry = tracetwin::tools::make_registry();
  const auto loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  if (!loaded.twin)
    throw std::invalid_argument("score: " + args.scenario +
                                " is not a twin scenario: a score needs the task's ground truth");
  if (!loaded.setup.given_path.empty())
    throw std::invalid_argument("score: " + args.scenario +
                                " executes a given path: there is no demonstration to score");
  if (out_dir.empty()) out_dir = "out/" + loaded.scenario.name + "_score";
  tracetwin::tools::remove_previous_outputs(out_dir);
  std::optional<tracetwin::tools::TrainingScore> score;
  tracetwin::tools::RunOptions opt;
  opt.progress = false;
  opt.training = &score;
  tracetwin::tools::run_scenario(loaded, out_dir, opt);
  if (!score) {
    std::cerr << "tracetwin: score: nothing to score (see " << out_dir << "/report.json)\n";
    return kExitError;
  }
  if (json)
    std::cout << tracetwin::tools::json_text(tracetwin::tools::training_json(*score, series), 1);
  else
    std::cout << tracetwin::tools::training_text(*score);
  return kExitOk;
}

// "LO,HI" as two numbers within [lo, hi].
std::array<double, 2> range_option(const std::string& option, const std::string& text, double lo,
                                   double hi) {
  const auto comma = text.find(',');
  if (comma == std::string::npos)
    throw std::invalid_argument(option + ": expected LOW,HIGH, got '" + text + "'");
  return {number_option(option, text.substr(0, comma), lo, hi),
          number_option(option, text.substr(comma + 1), lo, hi)};
}

int cmd_generate(const std::vector<std::string>& a) {
  // Every option takes a value: the one argument that is not an option or a value is the base
  // scenario or the family file, read first so that the options override its fields.
  std::size_t positional = 0;
  for (std::size_t i = 2; i < a.size(); ++i) {
    if (!a[i].empty() && a[i][0] == '-') {
      ++i;
    } else if (positional == 0) {
      positional = i;
    } else {
      throw std::invalid_argument("unexpected argument '" + a[i] +
                                  "' (one base scenario or family file)");
    }
  }
  tracetwin::tools::FamilySpec spec;
  spec.base = TRACETWIN_DEFAULT_SCENARIO;
  if (positional && tracetwin::tools::is_family_file(a[positional])) {
    spec = tracetwin::tools::load_family_file(a[positional]);
  } else if (positional) {
    spec.base = a[positional];
  }
  for (std::size_t i = 2; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&]() {
      if (i + 1 >= a.size()) throw std::invalid_argument(s + " needs a value");
      return a[++i];
    };
    if (i == positional) {
      continue;
    } else if (s == "--out") {
      spec.out_dir = value();
    } else if (s == "--count") {
      spec.count = static_cast<int>(integer_option(s, value(), 1, 100000));
    } else if (s == "--seed") {
      spec.seed = integer_option(s, value(), 0, std::numeric_limits<std::uint64_t>::max());
    } else if (s == "--dx-mm") {
      spec.dx_mm = range_option(s, value(), -5000, 5000);
    } else if (s == "--dy-mm") {
      spec.dy_mm = range_option(s, value(), -5000, 5000);
    } else if (s == "--yaw-deg") {
      spec.yaw_deg = range_option(s, value(), -360, 360);
    } else if (s == "--size-pct") {
      spec.size_pct = range_option(s, value(), 1, 1000);
    } else {
      throw std::invalid_argument("unknown option '" + s + "' (see tracetwin generate --help)");
    }
  }
  if (spec.out_dir.empty()) throw std::invalid_argument("generate: --out DIR is required");
  const auto registry = tracetwin::tools::make_registry();
  for (const auto& g : tracetwin::tools::generate_family(spec, registry)) {
    std::cout << g.file << ": work pose x " << g.x_mm << " mm, y " << g.y_mm << " mm, turned "
              << g.yaw_deg << " deg";
    if (!spec.workpieces.empty()) std::cout << ", " << g.workpiece << " " << g.task;
    if (!g.rejected.empty()) {
      using Kind = tracetwin::tools::PlacementProblem::Kind;
      std::cout << " (drawn again " << g.rejected.size() << "x:";
      const char* sep = " ";
      for (const auto& [kind, what] : {std::pair{Kind::task_reach, "task out of reach"},
                                       {Kind::tool_calibration, "in the tool calibration's way"},
                                       {Kind::scan_view, "the face beyond its edge unseen"}}) {
        const auto n = std::count_if(g.rejected.begin(), g.rejected.end(),
                                     [kind = kind](const auto& r) { return r.kind == kind; });
        if (n > 0) std::cout << sep << what << " " << n, sep = ", ";
      }
      std::cout << ")";
    }
    if (g.size_pct != std::array<double, 3>{100.0, 100.0, 100.0})
      std::cout << ", workpiece " << g.size_pct[0] << " / " << g.size_pct[1] << " / "
                << g.size_pct[2] << " %";
    std::cout << '\n';
  }
  return kExitOk;
}

int cmd_probe(const std::vector<std::string>& a) {
  if (a.size() < 3) throw std::invalid_argument("probe needs a device: robot, camera or tracker");
  const std::string device = a[2];
  std::vector<std::string> rest;
  std::string out_dir;
  bool still = false;
  double seconds = 5.0;
  for (std::size_t i = 3; i < a.size(); ++i) {
    if (a[i] == "--json") continue;  // JSON is the only output format
    if (a[i] == "--static") {
      still = true;
      continue;
    }
    if (a[i] == "--seconds") {
      if (i + 1 >= a.size()) throw std::invalid_argument("--seconds needs a number");
      seconds = number_option("--seconds", a[++i], 1e-3, 1e6);
      continue;
    }
    if (a[i] == "--out") {
      if (i + 1 >= a.size()) throw std::invalid_argument("--out needs a folder");
      out_dir = a[++i];
      continue;
    }
    rest.push_back(a[i]);
  }
  rest.insert(rest.begin(), {a[0], a[1]});
  const Args args = parse_scenario_args(rest, 2);
  if (device != "robot" && device != "camera" && device != "tracker") {
    throw std::invalid_argument("unknown device '" + device +
                                "': expected robot, camera or tracker");
  }
  const auto registry = tracetwin::tools::make_registry();
  const auto loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  if (device == "camera") return tracetwin::tools::probe_camera(loaded, out_dir, std::cout);
  if (device == "tracker") {
    return tracetwin::tools::probe_tracker(loaded, seconds, still, std::cout);
  }
  return tracetwin::tools::probe_robot(loaded, std::cout);
}

int cmd_calibrate(const std::vector<std::string>& a) {
  if (a.size() < 3) throw std::invalid_argument("calibrate needs what: pen");
  const std::string what = a[2];
  std::vector<std::string> rest(a.begin(), a.begin() + 2);
  int poses = 20;
  std::string out_file;
  for (std::size_t i = 3; i < a.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(a[i] + " needs a value");
      return a[++i];
    };
    if (a[i] == "--poses") {
      poses = static_cast<int>(integer_option("--poses", value(), 3, 1000));
    } else if (a[i] == "--out") {
      out_file = value();
    } else {
      rest.push_back(a[i]);
    }
  }
  const Args args = parse_scenario_args(rest, 2);
  if (what != "robot" && poses != 20)
    throw std::invalid_argument("--poses is for calibrate robot only");
  if (what == "pen" && !out_file.empty())
    throw std::invalid_argument("calibrate pen prints its result and writes no file: no --out");
  if (what == "robot") {
    const auto registry = tracetwin::tools::make_registry();
    const auto loaded =
        tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
    if (out_file.empty()) out_file = "out/" + loaded.scenario.name + "/robot_calibration.yaml";
    return tracetwin::tools::calibrate_robot(loaded, poses, out_file, std::cout);
  }
  if (what == "scanner") {
    const auto registry = tracetwin::tools::make_registry();
    const auto loaded =
        tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
    if (out_file.empty()) out_file = "out/" + loaded.scenario.name + "/scanner_calibration.yaml";
    return tracetwin::tools::calibrate_scanner(loaded, out_file, std::cout, std::cerr);
  }
  if (what == "all") {
    const auto registry = tracetwin::tools::make_registry();
    const auto loaded =
        tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
    if (out_file.empty()) out_file = "out/" + loaded.scenario.name + "/cell_calibration.yaml";
    tracetwin::tools::RunOptions opt;
    opt.calibration_file = out_file;
    return tracetwin::tools::run_scenario(
        loaded, (std::filesystem::path("out") / loaded.scenario.name / "calibration").string(),
        opt);
  }
  if (what != "pen")
    throw std::invalid_argument("unknown calibration '" + what +
                                "': expected all, pen, robot or scanner");
  const auto registry = tracetwin::tools::make_registry();
  const auto loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  return tracetwin::tools::calibrate_pen(loaded, std::cout);
}

int cmd_serve(const std::vector<std::string>& a) {
  if (a.size() < 3) throw std::invalid_argument("serve needs what: natnet, motoros or cell");
  const std::string what = a[2];
  tracetwin::tools::ServeOptions o;
  o.natnet = what == "natnet" || what == "cell";
  o.motoros = what == "motoros" || what == "cell";
  if (!o.natnet && !o.motoros)
    throw std::invalid_argument("unknown emulator '" + what +
                                "': expected natnet, motoros or cell");
  std::vector<std::string> rest(a.begin(), a.begin() + 2);
  for (std::size_t i = 3; i < a.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(a[i] + " needs a value");
      return a[++i];
    };
    if (a[i] == "--port") {
      // The data port (frames) is the next one, as Motive's 1510 and 1511.
      o.natnet_port = static_cast<int>(integer_option("--port", value(), 0, 65534));
    } else if (a[i] == "--motion-port") {
      o.motion_port = static_cast<int>(integer_option("--motion-port", value(), 0, 65535));
    } else if (a[i] == "--state-port") {
      o.state_port = static_cast<int>(integer_option("--state-port", value(), 0, 65535));
    } else if (a[i] == "--speed") {
      o.speed = number_option("--speed", value(), 0.0, 1e4);
    } else if (a[i] == "--seconds") {
      o.seconds = number_option("--seconds", value(), 0.0, 1e7);
    } else if (a[i] == "--natnet-version") {
      o.natnet_version = value();
      if (o.natnet_version != "3.0" && o.natnet_version != "3.1" && o.natnet_version != "4.0" &&
          o.natnet_version != "4.1")
        throw std::invalid_argument("--natnet-version: expected 3.0, 3.1, 4.0 or 4.1");
    } else if (a[i] == "--multicast") {
      o.multicast = true;
    } else if (a[i] == "--left-handed") {
      o.left_handed = true;
    } else if (a[i] == "--ready-file") {
      o.ready_file = value();
    } else {
      rest.push_back(a[i]);
    }
  }
  const Args args = parse_scenario_args(rest, 2);
  const auto registry = tracetwin::tools::make_registry();
  const auto loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  if (!loaded.twin)
    throw std::invalid_argument(
        "serve: the scenario must describe the twin (sim drivers and a cell)");
  return tracetwin::tools::serve(loaded, o);
}

// --db, --out and --jobs, shared by sweep and tune: true when a[i] is one of them (its value
// read, i moved onto it).
bool sweep_storage_option(const std::vector<std::string>& a, std::size_t& i,
                          tracetwin::tools::SweepOptions& o) {
  const std::string& opt = a[i];
  if (opt != "--db" && opt != "--out" && opt != "--jobs") return false;
  if (i + 1 >= a.size()) throw std::invalid_argument(opt + " needs a value");
  const std::string& v = a[++i];
  if (opt == "--db")
    o.db = v;
  else if (opt == "--out")
    o.out_dir = v;
  else
    o.jobs = integer_option("--jobs", v, 1, 1024);
  return true;
}

int cmd_sweep(const std::vector<std::string>& a) {
  if (a.size() < 3) throw std::invalid_argument("sweep needs a spec file (or merge)");
  tracetwin::tools::SweepOptions o;
  tracetwin::tools::SlurmOptions slurm;
  bool use_slurm = false, array_size_given = false, wait = false;
  std::vector<std::string> positional;
  for (std::size_t i = 2; i < a.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(a[i] + " needs a value");
      return a[++i];
    };
    if (sweep_storage_option(a, i, o)) {
      continue;
    } else if (a[i] == "--shard") {
      o.shard = tracetwin::tools::parse_shard(value());
    } else if (a[i] == "--slurm") {
      use_slurm = true;
    } else if (a[i] == "--array-size") {
      slurm.array_size = integer_option("--array-size", value(), 1, 100000);
      array_size_given = true;
    } else if (a[i] == "--wait") {
      wait = true;
    } else if (!a[i].empty() && a[i][0] == '-') {
      throw std::invalid_argument("sweep: unknown option '" + a[i] + "' (see tracetwin --help)");
    } else {
      positional.push_back(a[i]);
    }
  }
  if (positional.empty()) throw std::invalid_argument("sweep needs a spec file (or merge)");
  if (positional[0] == "report") {
    if (positional.size() != 2) throw std::invalid_argument("sweep report needs one database");
    if (use_slurm || array_size_given || wait || o.shard.count != 1 || !o.db.empty())
      throw std::invalid_argument("sweep report takes the database and --out FILE only");
    return tracetwin::tools::write_sweep_report(positional[1], o.out_dir, std::cout);
  }
  if (positional[0] == "merge") {
    if (o.db.empty()) throw std::invalid_argument("sweep merge needs --db OUT");
    if (use_slurm || array_size_given || wait || o.shard.count != 1 || !o.out_dir.empty())
      throw std::invalid_argument("sweep merge takes only --db OUT and the databases");
    return tracetwin::tools::merge_sweeps(
        o.db, std::vector<std::string>(positional.begin() + 1, positional.end()), std::cout);
  }
  if (positional.size() > 1)
    throw std::invalid_argument("sweep: unexpected argument '" + positional[1] +
                                "' (one spec per command)");
  if ((array_size_given || wait) && !use_slurm)
    throw std::invalid_argument("--array-size and --wait are for sweep --slurm");
  if (use_slurm && o.shard.count != 1)
    throw std::invalid_argument("sweep --slurm makes its own shards: no --shard");
  o.executable = std::filesystem::canonical("/proc/self/exe").string();
  o.version = TRACETWIN_VERSION;
  const auto spec = tracetwin::tools::load_sweep_spec(positional[0]);
  if (spec.tune)
    throw std::invalid_argument(positional[0] + ": a tune spec: run it with tracetwin tune");
  if (use_slurm) {
    slurm.wait = wait;
    return tracetwin::tools::submit_slurm(spec, o, slurm, std::cout);
  }
  return tracetwin::tools::run_sweep(spec, o, std::cerr);
}

int cmd_tune(const std::vector<std::string>& a) {
  tracetwin::tools::SweepOptions o;
  std::vector<std::string> positional;
  for (std::size_t i = 2; i < a.size(); ++i) {
    if (sweep_storage_option(a, i, o)) {
      continue;
    } else if (!a[i].empty() && a[i][0] == '-') {
      throw std::invalid_argument("tune: unknown option '" + a[i] + "' (see tracetwin --help)");
    } else {
      positional.push_back(a[i]);
    }
  }
  if (positional.size() != 1) throw std::invalid_argument("tune needs one spec file");
  o.executable = std::filesystem::canonical("/proc/self/exe").string();
  o.version = TRACETWIN_VERSION;
  return tracetwin::tools::run_tune(tracetwin::tools::load_sweep_spec(positional[0]), o, std::cout);
}

int cmd_compare(const std::vector<std::string>& a) {
  if (a.size() != 4)
    throw std::invalid_argument("compare needs two runs: A B (report.json or its folder)");
  return tracetwin::tools::compare_reports(a[2], a[3], std::cout);
}

int cmd_params(const std::vector<std::string>& a) {
  std::string format = "text", out_file;
  std::vector<std::string> rest(a.begin(), a.begin() + 2);
  for (std::size_t i = 2; i < a.size(); ++i) {
    if (a[i] == "--json" || a[i] == "--markdown") {
      format = a[i].substr(2);
    } else if (a[i] == "--out") {
      if (i + 1 >= a.size()) throw std::invalid_argument("params --out needs a file");
      out_file = a[++i];
    } else {
      rest.push_back(a[i]);
    }
  }
  tracetwin::core::PipelineParams p;
  if (rest.size() > 2) {  // a scenario or --set: the values it resolves
    const Args args = parse_scenario_args(rest, 2);
    const auto registry = tracetwin::tools::make_registry();
    p = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry).pipeline;
  }
  const std::string text = format == "json"       ? tracetwin::tools::params_json_text(p)
                           : format == "markdown" ? tracetwin::tools::params_markdown(p)
                                                  : tracetwin::tools::params_text(p);
  if (out_file.empty()) {
    std::cout << text;
    return kExitOk;
  }
  std::ofstream f(out_file, std::ios::binary);
  if (!(f << text) || !f.flush())
    throw std::runtime_error("params --out: cannot write " + out_file);
  return kExitOk;
}

int cmd_dump(const std::vector<std::string>& a) {
  if (a.size() < 3 || a[2] != "fakenect") throw std::invalid_argument("dump needs what: fakenect");
  std::vector<std::string> rest(a.begin(), a.begin() + 2), positional;
  int frames = 0;
  for (std::size_t i = 3; i < a.size(); ++i) {
    if (a[i] == "--frames") {
      if (i + 1 >= a.size()) throw std::invalid_argument("--frames needs a number");
      frames = static_cast<int>(integer_option("--frames", a[++i], 1, 100000));
    } else if (a[i] == "--set" || a[i] == "--seed") {
      rest.push_back(a[i]);
      if (i + 1 < a.size()) rest.push_back(a[++i]);
    } else if (!a[i].empty() && a[i][0] != '-') {
      positional.push_back(a[i]);
    } else {
      rest.push_back(a[i]);
    }
  }
  if (positional.empty()) throw std::invalid_argument("dump fakenect needs a folder DIR");
  const std::string dir = positional.back();
  positional.pop_back();
  rest.insert(rest.end(), positional.begin(), positional.end());
  const Args args = parse_scenario_args(rest, 2);
  const auto registry = tracetwin::tools::make_registry();
  const auto loaded = tracetwin::tools::load_and_validate(args.scenario, args.overrides, registry);
  return tracetwin::tools::dump_fakenect(loaded, dir, frames, std::cout);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> a(argv, argv + argc);
  if (a.size() < 2 || a[1] == "--help" || a[1] == "-h" || a[1] == "help") {
    std::cout << kUsage;
    return a.size() < 2 ? kExitError : kExitOk;
  }
  // `tracetwin COMMAND ... --help`: that command's part of the usage.
  if (std::find(a.begin() + 2, a.end(), "--help") != a.end() ||
      std::find(a.begin() + 2, a.end(), "-h") != a.end()) {
    std::cout << command_usage(a[1]);
    return kExitOk;
  }
  try {
    const std::string& cmd = a[1];
    if (cmd == "--version") {
      std::cout << "tracetwin " << TRACETWIN_VERSION << '\n';
      return kExitOk;
    }
    if (cmd == "check") return cmd_check(a);
    if (cmd == "run") return cmd_run(a);
    if (cmd == "probe") return cmd_probe(a);
    if (cmd == "calibrate") return cmd_calibrate(a);
    if (cmd == "serve") return cmd_serve(a);
    if (cmd == "dump") return cmd_dump(a);
    if (cmd == "sweep") return cmd_sweep(a);
    if (cmd == "compare") return cmd_compare(a);
    if (cmd == "tune") return cmd_tune(a);
    if (cmd == "score") return cmd_score(a);
    if (cmd == "ui") return cmd_ui(a);
    if (cmd == "generate") return cmd_generate(a);
    if (cmd == "params") return cmd_params(a);
    std::cerr << "tracetwin: unknown command '" << cmd << "' (see tracetwin --help)\n";
    return kExitError;
  } catch (const tracetwin::hal::ConfigError& e) {
    std::cerr << e.what() << '\n';
    return kExitError;
  } catch (const std::exception& e) {
    std::cerr << "tracetwin: " << e.what() << '\n';
    return kExitError;
  }
}
