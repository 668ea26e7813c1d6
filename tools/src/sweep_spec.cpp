#include "sweep_spec.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "splitmix.hpp"
#include "tracetwin/hal/config.hpp"

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {

// A YAML scalar's text as a JSON value: a number or a boolean where it reads as one, else text.
nlohmann::json json_value(const std::string& text) {
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v);
  if (!text.empty() && ec == std::errc() && p == end && std::isfinite(v)) return v;
  if (text == "true") return true;
  if (text == "false") return false;
  return text;
}

std::string number_text(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

ParameterSet read_assignments(hal::ConfigSection s) {
  ParameterSet out;
  for (const auto& k : s.keys()) out.emplace_back(k, s.text(k, ""));
  s.finish();
  return out;
}

std::vector<ParameterSet> read_grid(hal::ConfigSection grid) {
  std::vector<ParameterSet> sets{ParameterSet{}};
  const auto keys = grid.keys();
  if (keys.empty()) grid.error("", "is empty: expected at least one parameter with its values");
  for (const auto& k : keys) {
    const auto values = grid.texts(k, {});
    if (values.empty()) {
      grid.error(k, "has no values: expected a list like [0, 0.5, 1]");
      continue;
    }
    std::vector<ParameterSet> next;
    for (const auto& set : sets) {
      for (const auto& v : values) {
        next.push_back(set);
        next.back().emplace_back(k, v);
      }
    }
    sets = std::move(next);
  }
  grid.finish();
  return sets;
}

std::vector<ParameterSet> read_random(hal::ConfigSection r) {
  const auto count = r.integer("count", 0, 1, 100000);
  const auto seed = r.unsigned_integer("seed", 1);
  auto ranges = r.section("ranges");
  std::vector<std::pair<std::string, std::pair<double, double>>> bounds;
  const auto keys = ranges.keys();
  if (keys.empty()) ranges.error("", "is empty: expected KEY: [low, high] for each parameter");
  for (const auto& k : keys) {
    const auto lh = ranges.numbers(k, {});
    if (lh.size() != 2 || !(lh[0] < lh[1])) {
      ranges.error(k, "expected [low, high] with low < high");
      continue;
    }
    bounds.emplace_back(k, std::make_pair(lh[0], lh[1]));
  }
  ranges.finish();
  if (!r.has("count")) r.error("count", "is required: the number of draws");
  r.finish();
  std::uint64_t state = seed;
  std::vector<ParameterSet> sets;
  for (std::int64_t i = 0; i < count; ++i) {
    ParameterSet set;
    for (const auto& [k, b] : bounds)
      set.emplace_back(k, number_text(uniform(state, b.first, b.second)));
    sets.push_back(std::move(set));
  }
  return sets;
}

TuneSpec read_tune(hal::ConfigSection t, bool replays) {
  TuneSpec tune;
  auto ps = t.section("parameters");
  const auto keys = ps.keys();
  if (keys.empty()) ps.error("", "is required: KEY: [low, high] for each parameter to tune");
  for (const auto& k : keys) {
    const auto lh = ps.numbers(k, {});
    if (lh.size() != 2 || !(lh[0] < lh[1]))
      ps.error(k, "expected [low, high] with low < high");
    else
      tune.parameters.push_back({k, lh[0], lh[1]});
  }
  ps.finish();
  tune.metric = t.choice("metric", tune.metric, tunable_metrics());
  tune.percentile = t.number("percentile", tune.percentile, 1.0, 100.0);
  tune.miss_penalty = t.number("miss_penalty", tune.miss_penalty, 0.0, 1e6);
  tune.max_evaluations =
      static_cast<int>(t.integer("max_evaluations", tune.max_evaluations, 2, 10000));
  tune.algorithm = t.choice("algorithm", tune.algorithm, {"sbplx", "cobyla", "bobyqa", "crs2"});
  if (!replays) {
    for (double s : t.numbers("check_seeds", {})) {
      if (s < 0 || s != std::floor(s) || s > 9.0e15)
        t.error("check_seeds", "expected whole numbers >= 0, got " + number_text(s));
      else
        tune.check_seeds.push_back(static_cast<std::uint64_t>(s));
    }
  }
  if (replays) {
    if (t.has("check_seeds")) {
      t.numbers("check_seeds", {});
      t.error("check_seeds", "a tune over replays is checked on other recordings: check_replays");
    }
    tune.check_replays = t.texts("check_replays", {});
    for (const auto& r : tune.check_replays) {
      const fs::path p = fs::path(r).is_absolute() ? fs::path(r) : fs::path(t.directory()) / r;
      std::error_code ec;
      if (!fs::is_regular_file(p / "run.txt", ec))
        t.error("check_replays", "no recording " + p.string() + " (no run.txt in it)");
      tune.check_replay_files.push_back(p.lexically_normal().string());
    }
  } else if (t.has("check_replays")) {
    t.error("check_replays", "a tune over scenarios is checked on other seeds: check_seeds");
    t.texts("check_replays", {});
  }
  t.finish();
  return tune;
}

}  // namespace

std::string parameter_value_text(double v) {
  return number_text(v);
}

const std::vector<std::string>& tunable_metrics() {
  static const std::vector<std::string> m{"executed_corrected_max_mm", "executed_corrected_mean_mm",
                                          "executed_initial_max_mm", "reconstructed_max_mm",
                                          "orientation_mean_deg"};
  return m;
}

std::string SweepRun::parameters_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : parameters) j[k] = json_value(v);
  return j.dump();
}

std::string SweepRun::key() const {
  return scenario + "|" + std::to_string(seed) + "|" + parameters_json();
}

std::vector<std::string> SweepRun::overrides() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : parameters) out.push_back(k + "=" + v);
  return out;
}

SweepSpec load_sweep_spec(const std::string& file) {
  auto diag = std::make_shared<hal::ConfigDiagnostics>();
  auto root = hal::ConfigSection::load_file(file, diag);
  SweepSpec spec;
  spec.file = file;
  spec.name = root.text("name", fs::path(file).stem().string());
  if (spec.name.empty() || spec.name.find_first_of("/\\") != std::string::npos ||
      spec.name == "." || spec.name == "..")
    root.error("name", "expected a plain name (no folders), got '" + spec.name + "'");

  spec.replays = root.has("replays");
  if (spec.replays && (root.has("scenarios") || root.has("seeds") || root.has("seed_range")))
    root.error("replays", "give either replays: [recording folders] or scenarios with seeds");
  const std::string what = spec.replays ? "replays" : "scenarios";
  spec.scenarios = root.texts(what, {});
  if (spec.scenarios.empty())
    root.error(what, spec.replays ? "is empty: expected recording folders (run --record DIR)"
                                  : "is required: a list of scenario files");
  // A folder of scenarios (a generated family) stands for every .yaml in it, in name order.
  std::vector<std::string> listed;
  for (const auto& s : spec.scenarios) {
    const fs::path p = fs::path(s).is_absolute() ? fs::path(s) : fs::path(root.directory()) / s;
    std::error_code ec;
    if (spec.replays || !fs::is_directory(p, ec)) {
      listed.push_back(s);
      continue;
    }
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(p, ec))
      if (e.is_regular_file() && e.path().extension() == ".yaml")
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    if (names.empty()) root.error(what, "the folder " + p.string() + " holds no .yaml scenario");
    for (const auto& n : names) listed.push_back((fs::path(s) / n).string());
  }
  spec.scenarios = listed;
  for (const auto& s : spec.scenarios) {
    const fs::path p = fs::path(s).is_absolute() ? fs::path(s) : fs::path(root.directory()) / s;
    std::error_code ec;
    if (spec.replays && !fs::is_regular_file(p / "run.txt", ec))
      root.error(what, "no recording " + p.string() + " (no run.txt in it)");
    else if (!spec.replays && !fs::is_regular_file(p, ec))
      root.error(what, "no scenario file " + p.string());
    spec.scenario_files.push_back(p.lexically_normal().string());
  }

  spec.own_seeds = root.boolean("own_seeds", false);
  if (spec.own_seeds && (spec.replays || root.has("seeds") || root.has("seed_range")))
    root.error("own_seeds", "each scenario at its own seed: give no seeds or seed_range beside it");
  if (spec.replays || spec.own_seeds) {
    // Each recording's or scenario file's own seed (own_seeds_of).
  } else if (root.has("seeds") == root.has("seed_range")) {
    root.numbers("seeds", {});
    root.numbers("seed_range", {});
    root.error("seeds", "give either seeds: [a, b, ...], seed_range: [first, last] or "
                        "own_seeds: true");
  } else if (root.has("seeds")) {
    for (double s : root.numbers("seeds", {})) {
      if (s < 0 || s != std::floor(s) || s > 9.0e15)
        root.error("seeds", "expected whole numbers >= 0, got " + number_text(s));
      else
        spec.seeds.push_back(static_cast<std::uint64_t>(s));
    }
    if (spec.seeds.empty() && diag->empty()) root.error("seeds", "is empty: expected seeds");
  } else {
    const auto r = root.numbers("seed_range", {});
    if (r.size() != 2 || r[0] < 0 || r[1] < r[0] || r[0] != std::floor(r[0]) ||
        r[1] != std::floor(r[1]) || r[1] - r[0] > 1e6) {
      root.error("seed_range", "expected [first, last]: whole numbers, first <= last");
    } else {
      for (auto s = static_cast<std::uint64_t>(r[0]); s <= static_cast<std::uint64_t>(r[1]); ++s)
        spec.seeds.push_back(s);
    }
  }

  spec.fixed = read_assignments(root.section("fixed"));
  const int kinds = int(root.has("grid")) + int(root.has("sets")) + int(root.has("random")) +
                    int(root.has("tune"));
  if (kinds > 1) root.error("grid", "give one of grid, sets, random or tune");
  if (root.has("grid")) {
    spec.parameter_sets = read_grid(root.section("grid"));
  } else if (root.has("sets")) {
    for (auto& s : root.sections("sets")) spec.parameter_sets.push_back(read_assignments(s));
    if (spec.parameter_sets.empty()) root.error("sets", "is empty: expected a list of sets");
  } else if (root.has("random")) {
    spec.parameter_sets = read_random(root.section("random"));
  } else if (root.has("tune")) {
    spec.tune = read_tune(root.section("tune"), spec.replays);
    spec.parameter_sets.emplace_back();
  }
  if (spec.parameter_sets.empty() && kinds == 0) spec.parameter_sets.emplace_back();
  root.finish();
  diag->throw_if_any();
  return spec;
}

std::vector<SweepRun> plan_runs(const SweepSpec& spec) {
  std::vector<SweepRun> runs;
  for (const auto& set : spec.parameter_sets) {
    for (std::size_t s = 0; s < spec.scenarios.size(); ++s) {
      const std::vector<std::uint64_t> seeds =
          spec.replays || spec.own_seeds ? std::vector<std::uint64_t>{spec.replay_seeds.at(s)}
                                         : spec.seeds;
      for (const auto seed : seeds) {
        SweepRun r;
        r.scenario = spec.scenarios[s];
        r.scenario_file = spec.scenario_files[s];
        r.replay = spec.replays;
        r.seed = seed;
        r.parameters = spec.fixed;
        r.parameters.insert(r.parameters.end(), set.begin(), set.end());
        runs.push_back(std::move(r));
      }
    }
  }
  return runs;
}

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto whole = [&](const std::string& t, std::size_t& v) {
    const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    return !t.empty() && ec == std::errc() && p == t.data() + t.size();
  };
  Shard s;
  if (slash == std::string::npos || !whole(text.substr(0, slash), s.index) ||
      !whole(text.substr(slash + 1), s.count))
    throw std::invalid_argument("--shard: expected K/N (whole numbers), got '" + text + "'");
  if (s.count < 1 || s.index < 1 || s.index > s.count)
    throw std::invalid_argument("--shard " + text + ": K must be within 1.." +
                                std::to_string(s.count));
  return s;
}

std::vector<SweepRun> shard_of(const std::vector<SweepRun>& runs, Shard shard) {
  std::vector<SweepRun> out;
  for (std::size_t i = shard.index - 1; i < runs.size(); i += shard.count) out.push_back(runs[i]);
  return out;
}

}  // namespace tracetwin::tools
