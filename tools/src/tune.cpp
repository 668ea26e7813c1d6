#include "tune.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <nlopt.hpp>

#include "sweep_db.hpp"

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {

// Sbplx (Rowan's Subplex, a Nelder-Mead variant on subspaces) is the default: derivative-free,
// bound-constrained and tolerant of an objective that is a percentile over runs, piecewise
// flat and not smooth. BOBYQA and COBYLA model the objective (quadratic, linear) and suit a
// smooth one; CRS2 is global and needs far more evaluations.
nlopt::algorithm algorithm_of(const std::string& name) {
  if (name == "cobyla") return nlopt::LN_COBYLA;
  if (name == "bobyqa") return nlopt::LN_BOBYQA;
  if (name == "crs2") return nlopt::GN_CRS2_LM;
  return nlopt::LN_SBPLX;
}

double metric_of(const RunRow& r, const std::string& m) {
  if (m == "executed_corrected_max_mm") return r.executed_corrected_max_mm;
  if (m == "executed_corrected_mean_mm") return r.executed_corrected_mean_mm;
  if (m == "executed_initial_max_mm") return r.executed_initial_max_mm;
  if (m == "reconstructed_max_mm") return r.reconstructed_max_mm;
  if (m == "orientation_mean_deg") return r.orientation_mean_deg;
  throw std::invalid_argument("tune: no metric " + m);
}

struct Score {
  ParameterSet set;
  double objective = 0.0;
  double percentile = NAN;  ///< of the metric over the runs that measured it
  std::size_t runs = 0, missed = 0, unmeasured = 0;
  std::string report_dir;  ///< one of its runs' report folders
};

std::string set_text(const ParameterSet& set) {
  if (set.empty()) return "the defaults";
  std::string t;
  for (const auto& [k, v] : set) t += (t.empty() ? "" : ", ") + k + "=" + v;
  return t;
}

std::string number(double v) {
  std::ostringstream s;
  s << std::setprecision(4) << v;
  return s.str();
}

class Tuner {
 public:
  Tuner(SweepSpec spec, SweepOptions o, std::ostream& out)
      : spec_(std::move(spec)), tune_(*spec_.tune), o_(std::move(o)), out_(out) {}

  // The objective of `set` over the runs of `over` (the spec, or its check runs).
  Score evaluate(const ParameterSet& set, SweepSpec over) {
    over.tune.reset();
    over.parameter_sets = {set};
    validate_sweep(over);
    const auto planned = plan_runs(over);
    std::ostringstream log;
    if (run_sweep(over, o_, log) != 0) throw Interrupted();
    std::set<std::string> keys;
    for (const auto& r : planned) keys.insert(r.key());
    Score s;
    s.set = set;
    std::vector<double> values;
    for (const auto& row : SweepDb(o_.db).rows()) {
      if (!keys.count(row.key)) continue;
      ++s.runs;
      // A replay that stops where new parameters would move the robot cannot be judged on the
      // bounds of what it did not reach, and one that replays whole could: over replays only a
      // failure counts, so that both are judged alike. Over fresh runs every run that is not a
      // pass missed a bound or failed.
      const bool failed = row.status == "error" || row.status == "crash";
      if (over.replays ? failed : row.status != "pass") ++s.missed;
      const double v = metric_of(row, tune_.metric);
      if (std::isfinite(v))
        values.push_back(v);
      else
        ++s.unmeasured;
      if (s.report_dir.empty()) s.report_dir = row.report_dir;
    }
    if (s.runs != planned.size())
      throw std::runtime_error("tune: " + std::to_string(planned.size() - s.runs) +
                               " run(s) of an evaluation have no row in " + o_.db);
    if (values.empty()) {
      s.objective = 1e6;  // nothing measured: worse than any measured set
    } else {
      std::sort(values.begin(), values.end());
      const auto rank = static_cast<std::size_t>(
          std::ceil(tune_.percentile / 100.0 * static_cast<double>(values.size())));
      s.percentile = values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
      s.objective = s.percentile + tune_.miss_penalty * static_cast<double>(s.missed) /
                                       static_cast<double>(s.runs);
    }
    return s;
  }

  void print(const std::string& label, const Score& s) {
    out_ << "tune " << spec_.name << ": " << label << ": objective " << number(s.objective) << " (p"
         << number(tune_.percentile) << " " << tune_.metric << " " << number(s.percentile) << ", "
         << s.missed << "/" << s.runs << " missed"
         << (s.unmeasured ? ", " + std::to_string(s.unmeasured) + " unmeasured" : "") << ") with "
         << set_text(s.set) << std::endl;
  }

  // The start: the defaults' values as a run of them reports its parameters.
  std::vector<double> start_point(const Score& defaults) {
    nlohmann::json parameters;
    std::ifstream in(fs::path(defaults.report_dir) / "report.json");
    if (in) {
      try {
        parameters = nlohmann::json::parse(in).value("parameters", nlohmann::json::object());
      } catch (const nlohmann::json::exception&) {
      }
    }
    std::vector<double> u;
    for (const auto& p : tune_.parameters) {
      double v = NAN;
      const auto dot = p.key.find('.');
      if (p.key.rfind("pipeline.", 0) == 0 && dot != std::string::npos) {
        std::string path = p.key.substr(dot + 1);
        std::replace(path.begin(), path.end(), '.', '/');
        const nlohmann::json::json_pointer ptr("/" + path);
        if (parameters.contains(ptr) && parameters[ptr].is_number())
          v = parameters[ptr].get<double>();
      }
      const bool inside = std::isfinite(v) && v >= p.low && v <= p.high;
      out_ << "tune " << spec_.name << ": " << p.key << " in [" << number(p.low) << ", "
           << number(p.high) << "] starts at "
           << (inside ? number(v) + " (the default)"
                      : number(0.5 * (p.low + p.high)) +
                            (std::isfinite(v) ? " (the default " + number(v) + " is outside)"
                                              : " (no default reported)"))
           << "\n";
      u.push_back(inside ? (v - p.low) / (p.high - p.low) : 0.5);
    }
    return u;
  }

  ParameterSet set_at(const std::vector<double>& u) const {
    ParameterSet set;
    for (std::size_t i = 0; i < tune_.parameters.size(); ++i) {
      const auto& p = tune_.parameters[i];
      const double x = p.low + std::clamp(u[i], 0.0, 1.0) * (p.high - p.low);
      set.emplace_back(p.key, parameter_value_text(x));
    }
    return set;
  }

  int run() {
    o_.jobs = std::max<std::size_t>(o_.jobs, 1);
    // Every key and both ends of every range must be a valid run before anything runs.
    {
      SweepSpec probe = spec_;
      probe.tune.reset();
      probe.parameter_sets.clear();
      for (const double end : {0.0, 1.0})
        probe.parameter_sets.push_back(set_at(std::vector<double>(tune_.parameters.size(), end)));
      validate_sweep(probe);
    }
    try {
      const Score defaults = evaluate({}, spec_);
      print("defaults", defaults);
      Score best = defaults;
      std::vector<double> u = start_point(defaults);
      nlopt::opt opt(algorithm_of(tune_.algorithm), static_cast<unsigned>(u.size()));
      opt.set_lower_bounds(std::vector<double>(u.size(), 0.0));
      opt.set_upper_bounds(std::vector<double>(u.size(), 1.0));
      opt.set_maxeval(tune_.max_evaluations);
      opt.set_xtol_abs(1e-3);
      if (tune_.algorithm != "crs2") opt.set_initial_step(0.25);
      int n = 0;
      std::exception_ptr failure;
      struct Context {
        Tuner* self;
        Score* best;
        int* n;
        std::exception_ptr* failure;
      } ctx{this, &best, &n, &failure};
      opt.set_min_objective(
          [](const std::vector<double>& x, std::vector<double>&, void* data) {
            auto& c = *static_cast<Context*>(data);
            try {
              const Score s = c.self->evaluate(c.self->set_at(x), c.self->spec_);
              ++*c.n;
              c.self->print("evaluation " + std::to_string(*c.n), s);
              if (s.objective < c.best->objective) *c.best = s;
              return s.objective;
            } catch (...) {
              *c.failure = std::current_exception();
              throw nlopt::forced_stop();
            }
          },
          &ctx);
      double value = 0.0;
      try {
        opt.optimize(u, value);
      } catch (const nlopt::forced_stop&) {
      } catch (const nlopt::roundoff_limited&) {
      }
      if (failure) std::rethrow_exception(failure);
      report(defaults, best, n);
      return 0;
    } catch (const Interrupted&) {
      out_ << "tune " << spec_.name << ": interrupted; its evaluations so far are in " << o_.db
           << " and are reused when it runs again\n";
      return 130;
    }
  }

 private:
  struct Interrupted {};

  void report(const Score& defaults, const Score& best, int evaluations) {
    const double gain = defaults.objective - best.objective;
    out_ << "tune " << spec_.name << ": best of " << evaluations << " evaluations: objective "
         << number(best.objective) << " against " << number(defaults.objective)
         << " with the defaults (" << (gain > 0 ? "better by " : "no better: ") << number(gain)
         << (defaults.objective > 0 ? ", " + number(100.0 * gain / defaults.objective) + " %" : "")
         << ") with " << set_text(best.set) << "\n";
    std::string check;
    if (!tune_.check_seeds.empty() || !tune_.check_replays.empty()) {
      SweepSpec unseen = spec_;
      if (spec_.replays) {
        unseen.scenarios = tune_.check_replays;
        unseen.scenario_files = tune_.check_replay_files;
      } else {
        unseen.seeds = tune_.check_seeds;
      }
      const Score d = evaluate({}, unseen), b = evaluate(best.set, unseen);
      print("check, defaults", d);
      print("check, best", b);
      check = "# on runs it did not see: " + number(b.objective) + " against " +
              number(d.objective) + " with the defaults\n";
      out_ << "tune " << spec_.name << ": on runs it did not see: objective " << number(b.objective)
           << " against " << number(d.objective) << " with the defaults\n";
    }
    const fs::path file = fs::path(o_.out_dir) / "best.yaml";
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    std::ofstream f(file);
    f << "# tracetwin tune " << spec_.file << ": minimising the p" << number(tune_.percentile)
      << " of " << tune_.metric << " + " << number(tune_.miss_penalty)
      << " x the share of runs that miss a bound\n# over " << defaults.runs
      << " runs: " << number(best.objective) << " against " << number(defaults.objective)
      << " with the defaults, after " << evaluations << " evaluations\n"
      << check << "# tracetwin run SCENARIO --overlay " << file.string()
      << ", or include: [this file] in a scenario\n";
    // The keys nested as a scenario writes them.
    std::vector<std::string> open;
    ParameterSet sorted = best.set;  // keys that share a section next to each other
    std::sort(sorted.begin(), sorted.end());
    for (const auto& [key, value] : sorted) {
      std::vector<std::string> parts;
      std::stringstream ks(key);
      for (std::string part; std::getline(ks, part, '.');) parts.push_back(part);
      std::size_t common = 0;
      while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
        ++common;
      open.resize(common);
      for (std::size_t i = common; i + 1 < parts.size(); ++i) {
        f << std::string(2 * i, ' ') << parts[i] << ":\n";
        open.push_back(parts[i]);
      }
      f << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << value << "\n";
    }
    if (!f) throw std::runtime_error("tune: cannot write " + file.string());
    out_ << "tune " << spec_.name << ": the best parameters in " << file.string() << "\n";
  }

  SweepSpec spec_;
  TuneSpec tune_;
  SweepOptions o_;
  std::ostream& out_;
};

}  // namespace

int run_tune(SweepSpec spec, SweepOptions options, std::ostream& out) {
  if (!spec.tune)
    throw std::invalid_argument(spec.file + ": no tune: section (see tracetwin --help)");
  if (options.db.empty()) options.db = "out/sweeps/" + spec.name + ".sqlite";
  if (options.out_dir.empty()) options.out_dir = "out/sweeps/" + spec.name;
  Tuner t(std::move(spec), std::move(options), out);
  return t.run();
}

}  // namespace tracetwin::tools
