// A sweep specification (`tracetwin sweep SPEC.yaml`): which scenarios, seeds and parameter
// sets to run, expanded into one planned run per (scenario, seed, parameter set).
//
//   name: alpha                      # default: the file's stem
//   scenarios: [../default.yaml]     # relative to the spec's folder; a folder: its *.yaml
//   seeds: [1, 2, 3]                 # or seed_range: [1, 10] (both ends included), or
//                                    # own_seeds: true (each at the seed its file gives)
//   replays: [rec1, rec2]            # instead of scenarios and seeds: recordings (run
//                                    # --record) rerun with each parameter set (run --replay)
//   fixed: {pipeline.x: 1}           # set on every run (optional)
//   grid:                            # every combination, in the order written ...
//     pipeline.fusion.alpha: [0, 0.5, 1]
//   sets: [{pipeline.a: 1}, ...]     # ... or the listed sets ...
//   random: {count: 20, seed: 7, ranges: {pipeline.fusion.alpha: [0, 1]}}  # ... or draws
//   tune: {...}                      # ... or an optimiser's choice (TuneSpec, tracetwin tune)
//
// Parameter values are YAML scalars given to the run as `--set KEY=VALUE`.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace tracetwin::tools {

using ParameterSet = std::vector<std::pair<std::string, std::string>>;  ///< key, YAML value

struct SweepRun {
  std::string scenario;       ///< as the spec names it (a recording folder for a replay)
  std::string scenario_file;  ///< resolved against the spec's folder
  bool replay = false;        ///< `tracetwin run --replay scenario_file --set ...`
  std::uint64_t seed = 0;
  ParameterSet parameters;  ///< fixed first, then the set's own

  /// The parameters as one JSON object, keys sorted, numbers and booleans typed.
  std::string parameters_json() const;
  /// What identifies the run in a results database: scenario | seed | parameters_json.
  std::string key() const;
  /// `KEY=VALUE` for each parameter, for `tracetwin run --set`.
  std::vector<std::string> overrides() const;
};

/// `tune:` of a spec (`tracetwin tune`): what an optimiser searches and what it minimises.
///   tune:
///     parameters: {pipeline.fusion.alpha: [0, 1], pipeline.fusion.radius_mm: [10, 30]}
///     metric: executed_corrected_max_mm   # a headline column of the runs table
///     percentile: 90                      # of the metric over the spec's runs
///     miss_penalty: 1.0                   # times the share of runs that miss a bound (over
///                                         # replays: that fail)
///     max_evaluations: 20
///     algorithm: sbplx                    # sbplx | cobyla | bobyqa | crs2
///     check_seeds: [7, 8]                 # or check_replays: [...]: runs it did not see
struct TuneSpec {
  struct Parameter {
    std::string key;
    double low = 0.0, high = 1.0;
  };
  std::vector<Parameter> parameters;
  std::string metric = "executed_corrected_max_mm";
  double percentile = 90.0;
  double miss_penalty = 1.0;
  int max_evaluations = 20;
  std::string algorithm = "sbplx";
  std::vector<std::uint64_t> check_seeds;
  std::vector<std::string> check_replays;       ///< as written
  std::vector<std::string> check_replay_files;  ///< resolved
};

struct SweepSpec {
  std::string file;  ///< the spec file as given
  std::string name;
  std::vector<std::string> scenarios;       ///< as written (recording folders for replays)
  std::vector<std::string> scenario_files;  ///< resolved
  bool replays = false;                     ///< scenarios are recordings (`replays:`)
  bool own_seeds = false;                   ///< each scenario at its file's seed
  /// Seeds of every scenario; for replays or own_seeds, each recording's or file's own (set by
  /// the caller that reads them: replay_seeds[i] for scenarios[i]).
  std::vector<std::uint64_t> seeds;
  std::vector<std::uint64_t> replay_seeds;
  ParameterSet fixed;
  std::vector<ParameterSet> parameter_sets;  ///< at least one (empty: the defaults)
  std::optional<TuneSpec> tune;              ///< a tune spec: parameter_sets holds the defaults
};

/// A number as a parameter value: 6 significant digits (the text a run is given and keyed by).
std::string parameter_value_text(double v);

/// The headline metrics a tune may minimise (columns of the runs table).
const std::vector<std::string>& tunable_metrics();

/// Reads and checks a spec; throws hal::ConfigError naming the file, line and field of every
/// problem (unknown key, empty grid, a scenario file that does not exist, ...).
SweepSpec load_sweep_spec(const std::string& file);

/// Every run of the spec, parameter set by parameter set, then scenario, then seed (for
/// replays: each recording once, at its recorded seed).
std::vector<SweepRun> plan_runs(const SweepSpec& spec);

/// The K-th of N disjoint slices (`--shard K/N`, 1 <= K <= N): runs K-1, K-1+N, ...
struct Shard {
  std::size_t index = 1;
  std::size_t count = 1;
};
/// Parses "K/N"; throws std::invalid_argument naming what is wrong.
Shard parse_shard(const std::string& text);
std::vector<SweepRun> shard_of(const std::vector<SweepRun>& runs, Shard shard);

}  // namespace tracetwin::tools
