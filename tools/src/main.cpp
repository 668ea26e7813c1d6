// The tracetwin command line: one CLI11 subcommand per command, over the tools library. Only
// tools/ prints; libraries return values or throw.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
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
#include "sweep.hpp"
#include "sweep_report.hpp"
#include "training_score.hpp"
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

namespace tt = tracetwin::tools;

constexpr int kExitOk = 0;
constexpr int kExitError = 2;

// What each command does, shown under its options by `tracetwin COMMAND --help`.
const char* kDetails = R"(  tracetwin check [SCENARIO] [--set KEY=VALUE ...] [--seed N]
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
  tracetwin score --replay DIR [--json] [--series] [--out DIR]
      Operator training, headless: the scenario's demonstration (the simulated operator,
      operator.* sets its skill) scored against the task's ground truth as a trainer would:
      deviation max / mean along the task, coverage of its start and end, speed and tilt
      steadiness, pauses, hints, and the outcome the pipeline then achieves. Prints the score
      (--json: one JSON object, --series with the per-sample deviation); the run's report in
      DIR (default out/<scenario>_score). Exit 0 when scored, 2 when there was nothing to
      score (an error before or in the teach stage). --replay: the take of a twin's recorded
      run (run --record DIR), replayed and scored the same way.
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
      Every pipeline.* and calibration.* key with its value (the defaults, or as SCENARIO and
      --set resolve it), its range, unit and meaning; --json as an array, --markdown as
      docs/parameters.md.

)";

const char* kNotes = "SCENARIO defaults to " TRACETWIN_DEFAULT_SCENARIO R"(.
--set takes dotted keys, e.g. --set pipeline.resample_mm=1.0; they are validated like the file.
--overlay FILE gives every value of a YAML file of such keys (nested) as --set.
tracetwin COMMAND --help: the command's options and what it does.)";

// The entries of kDetails for `command` ("probe", "serve", "sweep merge"): its "  tracetwin
// COMMAND" lines and the indented lines under them.
std::string command_details(const std::string& command) {
  std::istringstream in(kDetails);
  std::string line, out;
  bool in_entry = false;
  const std::string head = "  tracetwin " + command;
  while (std::getline(in, line)) {
    if (line.rfind("  tracetwin ", 0) == 0) {
      const char next = line.size() > head.size() ? line[head.size()] : ' ';
      in_entry = line.rfind(head, 0) == 0 && (next == ' ' || next == '|');
    } else if (line.rfind("      ", 0) != 0 && line.rfind("                ", 0) != 0) {
      in_entry = false;
    }
    if (in_entry) out += line + "\n";
  }
  return out;
}

// Typed values, checked whole before CLI11 converts them; CLI11 puts the option's name before
// the message ("--seed: expected a whole number, got '12abc'").
CLI::Validator number_in(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double v = 0.0;
        const char* end = text.data() + text.size();
        const auto [p, ec] = std::from_chars(text.data(), end, v);
        if (text.empty() || ec != std::errc() || p != end || !std::isfinite(v))
          return "expected a number, got '" + text + "'";
        if (v < lo || v > hi) {
          std::ostringstream m;
          m << text << " is outside [" << lo << ", " << hi << "]";
          return m.str();
        }
        return {};
      },
      "", "number_in");
}
CLI::Validator whole_in(std::uint64_t lo, std::uint64_t hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        std::uint64_t v = 0;
        const char* end = text.data() + text.size();
        const auto [p, ec] = std::from_chars(text.data(), end, v);
        if (text.empty() || ec != std::errc() || p != end)
          return "expected a whole number, got '" + text + "'";
        if (v < lo || v > hi)
          return text + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        return {};
      },
      "", "whole_in");
}
// "LOW,HIGH": two numbers within [lo, hi].
CLI::Validator pair_in(double lo, double hi) {
  return CLI::Validator(
      [one = number_in(lo, hi)](std::string& text) -> std::string {
        const auto comma = text.find(',');
        if (comma == std::string::npos) return "expected LOW,HIGH, got '" + text + "'";
        for (std::string part : {text.substr(0, comma), text.substr(comma + 1)}) {
          const std::string problem = one(part);
          if (!problem.empty()) return problem;
        }
        return {};
      },
      "", "pair_in");
}
std::array<double, 2> pair_of(const std::string& checked) {
  const auto comma = checked.find(',');
  return {std::stod(checked.substr(0, comma)), std::stod(checked.substr(comma + 1))};
}

// The options every scenario command shares, in the order given (a later --set wins).
struct ScenarioArgs {
  std::string scenario = TRACETWIN_DEFAULT_SCENARIO;
  std::vector<std::string> overrides;  ///< --set, --overlay's keys and seed=N, in order
  std::vector<std::string> sets;       ///< the --set ones alone (a replay takes only these)
  CLI::Option* positional = nullptr;
  bool overlay_or_seed = false;
  bool given() const { return (positional && positional->count() > 0) || !overrides.empty(); }
};
std::shared_ptr<ScenarioArgs> scenario_options(CLI::App& c, bool with_positional = true) {
  auto s = std::make_shared<ScenarioArgs>();
  if (with_positional)
    s->positional =
        c.add_option("SCENARIO", s->scenario,
                     "scenario or hardware config (default " TRACETWIN_DEFAULT_SCENARIO ")");
  c.add_option_function<std::string>(
       "--set",
       [s](const std::string& v) {
         s->overrides.push_back(v);
         s->sets.push_back(v);
       },
       "a dotted key and its value, validated like the file")
      ->type_name("KEY=VALUE")
      ->trigger_on_parse();
  c.add_option_function<std::string>(
       "--overlay",
       [s](const std::string& file) {
         for (auto& o : tracetwin::hal::overlay_assignments(file)) s->overrides.push_back(o);
         s->overlay_or_seed = true;
       },
       "every key of a YAML file (nested) as --set")
      ->type_name("FILE")
      ->trigger_on_parse();
  c.add_option_function<std::uint64_t>(
       "--seed",
       [s](std::uint64_t seed) {
         s->overrides.push_back("seed=" + std::to_string(seed));
         s->overlay_or_seed = true;
       },
       "the twin's random seed (the scenario's seed: otherwise)")
      ->type_name("N")
      ->check(whole_in(0, std::numeric_limits<std::uint64_t>::max()))
      ->trigger_on_parse();
  return s;
}

// A command's subcommand, with its details as the help's footer.
CLI::App* command(CLI::App& parent, const std::string& name, const std::string& summary,
                  const std::string& details_of) {
  CLI::App* c = parent.add_subcommand(name, summary);
  const std::string details = command_details(details_of);
  if (!details.empty()) c->footer("\n" + details);
  return c;
}

// Each command: its subcommand and options, and what runs once they are parsed.
using Action = std::function<int()>;
struct Command {
  CLI::App* app;
  Action action;
};

Command add_check(CLI::App& top) {
  auto* c = command(top, "check", "validate a scenario or hardware config", "check");
  auto s = scenario_options(*c);
  return {c, [s] {
            const auto registry = tt::make_registry();
            try {
              tt::load_and_validate(s->scenario, s->overrides, registry);
            } catch (const tracetwin::hal::ConfigError& e) {
              for (const auto& i : e.issues()) std::cout << i.str() << '\n';
              std::cout << e.issues().size() << " problem(s) in " << s->scenario << '\n';
              return kExitError;
            }
            std::cout << "ok\n";
            return kExitOk;
          }};
}

struct RunArgs {
  std::string out_dir;
  tt::RunOptions opt;
};

// `run --replay DIR`: the recorded run's scenario and overrides, and the replay's own --set of
// the computing stages' parameters (pipeline.*), the calibrations' (calibration.*) or the
// bounds (expect.*); what describes the recorded cell, its devices or the seed cannot change.
int replay(const ScenarioArgs& s, RunArgs& r, const tracetwin::hal::DeviceRegistry& registry) {
  if ((s.positional && s.positional->count() > 0) || s.overlay_or_seed)
    throw std::invalid_argument(
        "run --replay takes the recording's scenario and only --set: no SCENARIO, --overlay or "
        "--seed");
  for (const auto& assignment : s.sets) {
    const std::string key = assignment.substr(0, assignment.find('='));
    if (!tt::replay_can_set(key))
      throw std::invalid_argument("run --replay --set " + key + ": " + tt::kReplayKeys);
    r.opt.replay_overrides.push_back(assignment);
  }
  const auto recorded = tt::read_recorded_run(r.opt.replay_dir);
  auto overrides = recorded.overrides;
  overrides.insert(overrides.end(), s.sets.begin(), s.sets.end());
  const auto loaded = tt::load_and_validate(recorded.scenario, overrides, registry);
  if (r.out_dir.empty()) r.out_dir = "out/" + loaded.scenario.name + "_replay";
  return tt::run_scenario(loaded, r.out_dir, r.opt);
}

Command add_run(CLI::App& top) {
  auto* c = command(top, "run", "run the pipeline headless and write its report", "run");
  auto s = scenario_options(*c);
  auto r = std::make_shared<RunArgs>();
  c->add_option("--out", r->out_dir, "the output folder (default out/<scenario>)")
      ->type_name("DIR");
  c->add_option("--record", r->opt.record_dir, "store every device stream in DIR")
      ->type_name("DIR");
  c->add_option("--replay", r->opt.replay_dir, "rerun the pipeline on a recording")
      ->type_name("DIR")
      ->excludes("--record");
  return {c, [s, r] {
            // An earlier run's report and programs go before anything can fail (a bad config,
            // a damaged recording): the folder never shows a verdict this run did not reach.
            if (!r->out_dir.empty()) tt::remove_previous_outputs(r->out_dir);
            const auto registry = tt::make_registry();
            if (!r->opt.replay_dir.empty()) return replay(*s, *r, registry);
            tt::LoadedScenario loaded;
            try {
              loaded = tt::load_and_validate(s->scenario, s->overrides, registry);
            } catch (const tracetwin::hal::ConfigError&) {
              // The scenario's own output folder must not go on showing an earlier verdict.
              const std::string name = tracetwin::hal::scenario_name_of(s->scenario, s->overrides);
              if (r->out_dir.empty() && !name.empty()) tt::remove_previous_outputs("out/" + name);
              throw;
            }
            if (r->out_dir.empty()) r->out_dir = "out/" + loaded.scenario.name;
            return tt::run_scenario(loaded, r->out_dir, r->opt);
          }};
}

Command add_ui(CLI::App& top) {
  auto* c = command(top, "ui", "the cell in a browser: live view, guided run, training", "ui");
  auto s = scenario_options(*c);
  auto o = std::make_shared<tt::UiOptions>();
  c->add_option("--port", o->port, "the page's port (default 8080)")->check(whole_in(0, 65535));
  c->add_option("--bind", o->bind, "the address to listen on (default 127.0.0.1)")
      ->type_name("ADDR");
  c->add_flag("--train", o->train, "operator training: scored attempts");
  c->add_option("--trainee", o->trainee, "whose attempts (letters, digits, _ and -)")
      ->type_name("NAME")
      ->needs("--train");
  c->add_option("--db", o->db, "the attempts' SQLite file")->type_name("FILE")->needs("--train");
  c->add_option("--out", o->out_dir, "the output folder")->type_name("DIR");
  c->add_option("--assets", o->assets_dir, "the front end's folder (default the build's)")
      ->type_name("DIR");
  c->add_option("--speed", o->speed, "simulated seconds per wall second while demonstrating")
      ->check(number_in(0.0, 1e6));
  c->add_option("--ready-file", o->ready_file, "written with the address once it listens")
      ->type_name("FILE");
  return {c, [s, o] {
            o->scenario = s->scenario;
            o->overrides = s->overrides;
            return tt::run_ui(*o);
          }};
}

struct ScoreArgs {
  std::string out_dir, replay_dir;
  bool json = false, series = false;
};

int score(const ScenarioArgs& s, const ScoreArgs& a) {
  const auto registry = tt::make_registry();
  if (!a.replay_dir.empty() && s.given())
    throw std::invalid_argument(
        "score --replay takes the recording's scenario: no SCENARIO, "
        "--set, --overlay or --seed");
  tt::LoadedScenario loaded;
  if (a.replay_dir.empty()) {
    loaded = tt::load_and_validate(s.scenario, s.overrides, registry);
  } else {  // a recorded take: the recorded run replayed, its demonstration scored
    const auto recorded = tt::read_recorded_run(a.replay_dir);
    loaded = tt::load_and_validate(recorded.scenario, recorded.overrides, registry);
  }
  const std::string what = a.replay_dir.empty() ? s.scenario : a.replay_dir;
  if (!loaded.twin)
    throw std::invalid_argument("score: " + what +
                                " is not a twin scenario: a score needs the task's ground truth");
  if (!loaded.setup.given_path.empty())
    throw std::invalid_argument("score: " + what +
                                " executes a given path: there is no demonstration to score");
  const std::string out_dir =
      a.out_dir.empty() ? "out/" + loaded.scenario.name + "_score" : a.out_dir;
  tt::remove_previous_outputs(out_dir);
  std::optional<tt::TrainingScore> result;
  tt::RunOptions opt;
  opt.progress = false;
  opt.training = &result;
  opt.replay_dir = a.replay_dir;
  tt::run_scenario(loaded, out_dir, opt);
  if (!result) {
    std::cerr << "tracetwin: score: nothing to score (see " << out_dir << "/report.json)\n";
    return kExitError;
  }
  if (a.json)
    std::cout << tt::json_text(tt::training_json(*result, a.series), 1);
  else
    std::cout << tt::training_text(*result);
  return kExitOk;
}

Command add_score(CLI::App& top) {
  auto* c = command(top, "score", "operator training, headless: a demonstration's score", "score");
  auto s = scenario_options(*c);
  auto a = std::make_shared<ScoreArgs>();
  c->add_flag("--json", a->json, "the score as one JSON object");
  c->add_flag("--series", a->series, "with the per-sample deviation")->needs("--json");
  c->add_option("--out", a->out_dir, "the run's output folder")->type_name("DIR");
  c->add_option("--replay", a->replay_dir, "score a recorded take (a twin's run --record DIR)")
      ->type_name("DIR");
  return {c, [s, a] { return score(*s, *a); }};
}

void print_generated(const tt::FamilySpec& spec, const tt::GeneratedScenario& g) {
  std::cout << g.file << ": work pose x " << g.x_mm << " mm, y " << g.y_mm << " mm, turned "
            << g.yaw_deg << " deg";
  if (!spec.workpieces.empty()) std::cout << ", " << g.workpiece << " " << g.task;
  if (!g.rejected.empty()) {
    using Kind = tt::PlacementProblem::Kind;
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
    std::cout << ", workpiece " << g.size_pct[0] << " / " << g.size_pct[1] << " / " << g.size_pct[2]
              << " %";
  std::cout << '\n';
}

struct GenerateArgs {
  std::string base = TRACETWIN_DEFAULT_SCENARIO, out_dir, dx, dy, yaw, size;
  int count = 20;
  std::uint64_t seed = 1;
  CLI::Option *count_opt, *seed_opt, *dx_opt, *dy_opt, *yaw_opt, *size_opt, *base_opt;
};

Command add_generate(CLI::App& top) {
  auto* c = command(top, "generate", "a family of scenarios from one", "generate");
  auto g = std::make_shared<GenerateArgs>();
  g->base_opt = c->add_option("BASE", g->base, "the base scenario or a family file");
  c->add_option("--out", g->out_dir, "the folder the scenarios are written to")
      ->type_name("DIR")
      ->required();
  g->count_opt = c->add_option("--count", g->count, "scenarios drawn (default 20)")
                     ->check(whole_in(1, 100000));
  g->seed_opt = c->add_option("--seed", g->seed, "of the draws (default 1)")
                    ->check(whole_in(0, std::numeric_limits<std::uint64_t>::max()));
  g->dx_opt = c->add_option("--dx-mm", g->dx, "offsets along x")->check(pair_in(-5000, 5000));
  g->dy_opt = c->add_option("--dy-mm", g->dy, "offsets along y")->check(pair_in(-5000, 5000));
  g->yaw_opt =
      c->add_option("--yaw-deg", g->yaw, "turns about the vertical")->check(pair_in(-360, 360));
  g->size_opt = c->add_option("--size-pct", g->size, "a box's or cylinder's size, per cent")
                    ->check(pair_in(1, 1000));
  return {c, [g] {
            // The options override the family file's fields.
            tt::FamilySpec spec;
            spec.base = TRACETWIN_DEFAULT_SCENARIO;
            if (g->base_opt->count() && tt::is_family_file(g->base))
              spec = tt::load_family_file(g->base);
            else if (g->base_opt->count())
              spec.base = g->base;
            spec.out_dir = g->out_dir;
            if (g->count_opt->count()) spec.count = g->count;
            if (g->seed_opt->count()) spec.seed = g->seed;
            if (g->dx_opt->count()) spec.dx_mm = pair_of(g->dx);
            if (g->dy_opt->count()) spec.dy_mm = pair_of(g->dy);
            if (g->yaw_opt->count()) spec.yaw_deg = pair_of(g->yaw);
            if (g->size_opt->count()) spec.size_pct = pair_of(g->size);
            const auto registry = tt::make_registry();
            for (const auto& generated : tt::generate_family(spec, registry))
              print_generated(spec, generated);
            return kExitOk;
          }};
}

// One "key.path: value" line per figure of `j`: objects opened, arrays and texts as they are.
void print_figures(const nlohmann::ordered_json& j, const std::string& prefix) {
  for (const auto& [key, value] : j.items()) {
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    if (value.is_object())
      print_figures(value, path);
    else
      std::cout << path << ": " << (value.is_string() ? value.get<std::string>() : value.dump())
                << '\n';
  }
}

// A probe's JSON as it is (--json), or one "key.path: value" line per figure.
int print_probe(bool json, const std::function<int(std::ostream&)>& probe) {
  std::ostringstream text;
  const int rc = probe(text);
  if (json)
    std::cout << text.str();
  else
    print_figures(nlohmann::ordered_json::parse(text.str()), "");
  return rc;
}

Command add_probe(CLI::App& top) {
  auto* p = command(top, "probe", "measure a device: robot, camera or tracker", "probe");
  p->require_subcommand(1);
  struct ProbeArgs {
    std::shared_ptr<ScenarioArgs> robot, camera, tracker;
    bool json = false, still = false;
    double seconds = 5.0;
    std::string out_dir;
  };
  auto a = std::make_shared<ProbeArgs>();
  auto* robot =
      command(*p, "robot", "accuracy over the table, IK rate, real-time factor", "probe robot");
  auto* camera =
      command(*p, "camera", "30 frames: captures per second, valid fraction", "probe camera");
  auto* tracker =
      command(*p, "tracker", "S seconds of tracking: per body figures", "probe tracker");
  a->robot = scenario_options(*robot);
  a->camera = scenario_options(*camera);
  a->tracker = scenario_options(*tracker);
  for (auto* d : {robot, camera, tracker})
    d->add_flag("--json", a->json, "one JSON object (otherwise one line per figure)");
  camera->add_option("--out", a->out_dir, "write the frames' PNGs here")->type_name("DIR");
  tracker->add_option("--seconds", a->seconds, "how long (default 5)")->check(number_in(1e-3, 1e6));
  tracker->add_flag("--static", a->still, "the pen held still instead of demonstrating");
  return {p, [a, robot, camera] {
            const ScenarioArgs& s = robot->parsed()    ? *a->robot
                                    : camera->parsed() ? *a->camera
                                                       : *a->tracker;
            const auto registry = tt::make_registry();
            const auto loaded = tt::load_and_validate(s.scenario, s.overrides, registry);
            return print_probe(a->json, [&](std::ostream& out) {
              if (robot->parsed()) return tt::probe_robot(loaded, out);
              if (camera->parsed()) return tt::probe_camera(loaded, a->out_dir, out);
              return tt::probe_tracker(loaded, a->seconds, a->still, out);
            });
          }};
}

Command add_calibrate(CLI::App& top) {
  auto* c = command(top, "calibrate", "a calibration on its own: pen, robot, all or scanner",
                    "calibrate");
  c->require_subcommand(1);
  struct CalibrateArgs {
    std::shared_ptr<ScenarioArgs> pen, robot, all, scanner;
    int poses = 20;
    std::string out_file;
  };
  auto a = std::make_shared<CalibrateArgs>();
  auto* pen = command(*c, "pen", "the pen's tip by pivoting", "calibrate pen");
  auto* robot = command(*c, "robot", "robot against tracker: T_tracker_base", "calibrate robot");
  auto* all = command(*c, "all", "every calibration a run makes, into one file", "calibrate all");
  auto* scanner = command(*c, "scanner", "the Kinect's mount (hand-eye)", "calibrate scanner");
  a->pen = scenario_options(*pen);
  a->robot = scenario_options(*robot);
  a->all = scenario_options(*all);
  a->scanner = scenario_options(*scanner);
  robot->add_option("--poses", a->poses, "robot poses measured (default 20)")
      ->check(whole_in(3, 1000));
  for (auto* w : {robot, all, scanner})
    w->add_option("--out", a->out_file, "the YAML written (default out/<scenario>/...)")
        ->type_name("FILE");
  return {c, [a, pen, robot, all] {
            const ScenarioArgs& s = pen->parsed()     ? *a->pen
                                    : robot->parsed() ? *a->robot
                                    : all->parsed()   ? *a->all
                                                      : *a->scanner;
            const auto registry = tt::make_registry();
            const auto loaded = tt::load_and_validate(s.scenario, s.overrides, registry);
            const std::string folder = "out/" + loaded.scenario.name;
            std::string file = a->out_file;
            if (pen->parsed()) return tt::calibrate_pen(loaded, std::cout);
            if (robot->parsed()) {
              if (file.empty()) file = folder + "/robot_calibration.yaml";
              return tt::calibrate_robot(loaded, a->poses, file, std::cout);
            }
            if (all->parsed()) {
              tt::RunOptions opt;
              opt.calibration_file = file.empty() ? folder + "/cell_calibration.yaml" : file;
              return tt::run_scenario(loaded, folder + "/calibration", opt);
            }
            if (file.empty()) file = folder + "/scanner_calibration.yaml";
            return tt::calibrate_scanner(loaded, file, std::cout, std::cerr);
          }};
}

// The emulators' options, each on the emulators it applies to.
void serve_options(CLI::App& c, tt::ServeOptions& o) {
  if (o.natnet) {
    // The data port (frames) is the next one, as Motive's 1510 and 1511.
    c.add_option("--port", o.natnet_port, "NatNet's command port (default 1510)")
        ->check(whole_in(0, 65534));
    c.add_option("--natnet-version", o.natnet_version, "the NatNet version spoken")
        ->check(CLI::IsMember({"3.0", "3.1", "4.0", "4.1"}));
    c.add_flag("--multicast", o.multicast, "frames by multicast, not unicast");
    c.add_flag("--left-handed", o.left_handed, "Motive's left-handed coordinates");
  }
  if (o.motoros) {
    c.add_option("--motion-port", o.motion_port, "MotoROS motion port (default 50240)")
        ->check(whole_in(0, 65535));
    c.add_option("--state-port", o.state_port, "MotoROS state port (default 50241)")
        ->check(whole_in(0, 65535));
  }
  c.add_option("--speed", o.speed, "simulated seconds per wall second (0: as fast as possible)")
      ->check(number_in(0.0, 1e4));
  c.add_option("--seconds", o.seconds, "stop after this much simulated time (0: never)")
      ->check(number_in(0.0, 1e7));
  c.add_option("--ready-file", o.ready_file, "written once the sockets listen")->type_name("FILE");
}

Command add_serve(CLI::App& top) {
  auto* c = command(top, "serve", "emulate the real devices over loopback", "serve");
  c->require_subcommand(1);
  std::vector<std::pair<CLI::App*, std::shared_ptr<tt::ServeOptions>>> kinds;
  std::vector<std::shared_ptr<ScenarioArgs>> args;
  for (const auto& [name, summary] : {std::pair{"natnet", "Motive's NatNet server"},
                                      {"motoros", "the MotoROS controller"},
                                      {"cell", "both on one world"}}) {
    auto o = std::make_shared<tt::ServeOptions>();
    o->natnet = std::string(name) != "motoros";
    o->motoros = std::string(name) != "natnet";
    auto* k = command(*c, name, summary, "serve");
    args.push_back(scenario_options(*k));
    serve_options(*k, *o);
    kinds.emplace_back(k, o);
  }
  return {c, [kinds, args] {
            for (std::size_t i = 0; i < kinds.size(); ++i) {
              if (!kinds[i].first->parsed()) continue;
              const auto registry = tt::make_registry();
              const auto loaded =
                  tt::load_and_validate(args[i]->scenario, args[i]->overrides, registry);
              if (!loaded.twin || loaded.scenario.tracker.driver != "sim")
                throw std::invalid_argument(
                    "serve: the scenario must describe the twin (sim drivers and a cell)");
              return tt::serve(loaded, *kinds[i].second);
            }
            return kExitError;
          }};
}

Command add_dump(CLI::App& top) {
  auto* c = command(top, "dump", "write the twin's Kinect as a fakenect recording", "dump");
  c->require_subcommand(1);
  auto* f =
      command(*c, "fakenect", "the frames the pipeline captures, or N frames", "dump fakenect");
  auto s = scenario_options(*f, false);
  struct DumpArgs {
    std::vector<std::string> positional;
    int frames = 0;
  };
  auto a = std::make_shared<DumpArgs>();
  f->add_option("SCENARIO DIR", a->positional, "[SCENARIO] and the folder written")
      ->expected(1, 2)
      ->required();
  f->add_option("--frames", a->frames, "N frames at the robot's start")->check(whole_in(1, 100000));
  return {c, [s, a] {
            const std::string dir = a->positional.back();
            if (a->positional.size() == 2) s->scenario = a->positional.front();
            const auto registry = tt::make_registry();
            const auto loaded = tt::load_and_validate(s->scenario, s->overrides, registry);
            return tt::dump_fakenect(loaded, dir, a->frames, std::cout);
          }};
}

void storage_options(CLI::App& c, tt::SweepOptions& o) {
  c.add_option("--jobs", o.jobs, "runs at a time (default 1)")->check(whole_in(1, 1024));
  c.add_option("--db", o.db, "the SQLite file (default out/sweeps/<name>.sqlite)")
      ->type_name("FILE");
  c.add_option("--out", o.out_dir, "the runs' folders (default out/sweeps/<name>)")
      ->type_name("DIR");
}

Command add_sweep(CLI::App& top) {
  auto* c = command(top, "sweep", "run a sweep spec; merge or report sweeps", "sweep");
  struct SweepArgs {
    std::string spec, shard, report_db, report_out, merge_db;
    std::vector<std::string> merge_inputs;
    tt::SweepOptions o;
    tt::SlurmOptions slurm;
    bool use_slurm = false;
  };
  auto a = std::make_shared<SweepArgs>();
  c->require_subcommand(0, 1);
  c->add_option("SPEC", a->spec, "the sweep spec (YAML)");
  storage_options(*c, a->o);
  c->add_option("--shard", a->shard, "only the K-th of N disjoint slices")->type_name("K/N");
  auto* slurm = c->add_flag("--slurm", a->use_slurm, "submit to Slurm as an array job");
  c->add_option("--array-size", a->slurm.array_size, "the array's tasks (default 4)")
      ->check(whole_in(1, 100000))
      ->needs(slurm);
  c->add_flag("--wait", a->slurm.wait, "return when the merge has ended")->needs(slurm);
  c->get_option("--shard")->excludes(slurm);
  auto* merge = command(*c, "merge", "every row of sweep databases into one", "sweep merge");
  merge->add_option("--db", a->merge_db, "the database written")->type_name("OUT")->required();
  merge->add_option("DB", a->merge_inputs, "the databases merged")->required();
  auto* report = command(*c, "report", "one HTML page over a sweep", "sweep report");
  report->add_option("DB", a->report_db, "the sweep's database")->required();
  report->add_option("--out", a->report_out, "the page (default DB with .html)")->type_name("FILE");
  return {c, [a, merge, report] {
            if (merge->parsed()) return tt::merge_sweeps(a->merge_db, a->merge_inputs, std::cout);
            if (report->parsed())
              return tt::write_sweep_report(a->report_db, a->report_out, std::cout);
            if (a->spec.empty()) throw CLI::RequiredError("SPEC");
            if (!a->shard.empty()) a->o.shard = tt::parse_shard(a->shard);
            a->o.executable = std::filesystem::canonical("/proc/self/exe").string();
            a->o.version = TRACETWIN_VERSION;
            const auto spec = tt::load_sweep_spec(a->spec);
            if (spec.tune)
              throw std::invalid_argument(a->spec + ": a tune spec: run it with tracetwin tune");
            if (a->use_slurm) return tt::submit_slurm(spec, a->o, a->slurm, std::cout);
            return tt::run_sweep(spec, a->o, std::cerr);
          }};
}

Command add_tune(CLI::App& top) {
  auto* c = command(top, "tune", "minimise a spec's objective over its parameters", "tune");
  struct TuneArgs {
    std::string spec;
    tt::SweepOptions o;
  };
  auto a = std::make_shared<TuneArgs>();
  c->add_option("SPEC", a->spec, "the tune spec (YAML)")->required();
  storage_options(*c, a->o);
  return {c, [a] {
            a->o.executable = std::filesystem::canonical("/proc/self/exe").string();
            a->o.version = TRACETWIN_VERSION;
            return tt::run_tune(tt::load_sweep_spec(a->spec), a->o, std::cout);
          }};
}

Command add_compare(CLI::App& top) {
  auto* c = command(top, "compare", "where two runs' parameters and metrics differ", "compare");
  auto runs = std::make_shared<std::vector<std::string>>();
  c->add_option("A B", *runs, "two report.json files or their folders")->expected(2)->required();
  return {c, [runs] { return tt::compare_reports((*runs)[0], (*runs)[1], std::cout); }};
}

Command add_params(CLI::App& top) {
  auto* c = command(top, "params", "every pipeline.* and calibration.* key: value, range, meaning",
                    "params");
  auto s = scenario_options(*c);
  struct ParamsArgs {
    bool json = false, markdown = false;
    std::string out_file;
  };
  auto a = std::make_shared<ParamsArgs>();
  auto* json = c->add_flag("--json", a->json, "as a JSON array");
  c->add_flag("--markdown", a->markdown, "as docs/parameters.md")->excludes(json);
  c->add_option("--out", a->out_file, "write to FILE instead of stdout")->type_name("FILE");
  return {c, [s, a] {
            tracetwin::core::PipelineParams p;
            tracetwin::core::PipelineSetup setup;
            if (s->given()) {  // the values the scenario and --set resolve
              const auto registry = tt::make_registry();
              const auto loaded = tt::load_and_validate(s->scenario, s->overrides, registry);
              p = loaded.pipeline;
              setup = loaded.setup;
            }
            const std::string text = a->json       ? tt::params_json_text(p, setup)
                                     : a->markdown ? tt::params_markdown(p, setup)
                                                   : tt::params_text(p, setup);
            if (a->out_file.empty()) {
              std::cout << text;
              return kExitOk;
            }
            std::ofstream f(a->out_file, std::ios::binary);
            if (!(f << text) || !f.flush())
              throw std::runtime_error("params --out: cannot write " + a->out_file);
            return kExitOk;
          }};
}

// Every subcommand of `app`.
std::vector<const CLI::App*> subcommands_of(const CLI::App& app) {
  return app.get_subcommands([](const CLI::App*) { return true; });
}
bool has_command(const CLI::App& app, const std::string& name) {
  for (const CLI::App* c : subcommands_of(app))
    if (c->get_name() == name) return true;
  return false;
}

// "tracetwin calibrate pen": the commands given, as far as they were parsed.
std::string selected(const CLI::App& app) {
  std::string chain = app.get_name();
  for (const CLI::App* a = &app; !a->get_subcommands().empty();) {
    a = a->get_subcommands().front();
    chain += " " + a->get_name();
  }
  return chain;
}

// CLI11's message, or for a command given without the one it needs, which ones it takes.
std::string parse_problem(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App* last = &app;
  while (!last->get_subcommands().empty()) last = last->get_subcommands().front();
  if (dynamic_cast<const CLI::RequiredError*>(&e) && last->get_require_subcommand_min() > 0 &&
      last->get_subcommands().empty()) {
    std::string names;
    for (const CLI::App* sub : subcommands_of(*last))
      names += (names.empty() ? "" : ", ") + sub->get_name();
    return selected(app).substr(app.get_name().size() + 1) + " needs one of: " + names;
  }
  return e.what();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("tracetwin — a digital twin for robot programming by demonstration", "tracetwin");
  app.footer(std::string("\n") + kNotes);
  app.set_version_flag("--version", std::string("tracetwin ") + TRACETWIN_VERSION);
  app.require_subcommand(1);
  std::vector<Command> commands;
  for (const auto& add :
       {add_check, add_run, add_probe, add_calibrate, add_serve, add_dump, add_sweep, add_tune,
        add_score, add_ui, add_generate, add_compare, add_params})
    commands.push_back(add(app));
  if (argc < 2) {
    std::cout << app.help();
    return kExitError;
  }
  if (argv[1][0] != '-' && !has_command(app, argv[1])) {
    std::cerr << "tracetwin: unknown command '" << argv[1] << "' (see tracetwin --help)\n";
    return kExitError;
  }
  try {
    app.parse(argc, argv);
    for (const auto& c : commands)
      if (c.app->parsed()) return c.action();
    return kExitError;
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "tracetwin: " << parse_problem(app, e) << " (see " << selected(app)
              << " --help)\n";
    return kExitError;
  } catch (const tracetwin::hal::ConfigError& e) {
    std::cerr << e.what() << '\n';
    return kExitError;
  } catch (const std::exception& e) {
    std::cerr << "tracetwin: " << e.what() << '\n';
    return kExitError;
  }
}
