#include "sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "recording.hpp"
#include "sweep_db.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

volatile sig_atomic_t g_stop = 0;
void on_stop_signal(int) {
  g_stop = 1;
}

// SIGINT / SIGTERM set g_stop for as long as this lives (no SA_RESTART: waitpid returns).
class StopSignals {
 public:
  StopSignals() {
    g_stop = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {
  }, old_term_{};
};

std::string absolute(const std::string& p) {
  return fs::absolute(p).lexically_normal().string();
}

std::string default_db(const SweepSpec& spec) {
  return "out/sweeps/" + spec.name + ".sqlite";
}
std::string default_out(const SweepSpec& spec) {
  return "out/sweeps/" + spec.name;
}

// FNV-1a, 64 bits: a short stable folder name for a run.
std::string short_hash(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  std::ostringstream o;
  o << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

std::string run_dir(const std::string& out, const SweepRun& r) {
  return (fs::path(out) / fs::path(r.scenario).stem() /
          ("s" + std::to_string(r.seed) + "_" + short_hash(r.key())))
      .string();
}

}  // namespace

// Each parameter set is checked on the first scenario, each scenario with the first set: a key
// or a value the scenario schema refuses fails here, before any run.
void validate_sweep(SweepSpec& spec) {
  const auto registry = make_registry();
  // A recording's scenario and overrides, as `run --replay` reads them.
  auto recorded = [&](std::size_t s, std::vector<std::string> extra) {
    const auto rec = read_recorded_run(spec.scenario_files[s]);
    auto overrides = rec.overrides;
    overrides.insert(overrides.end(), extra.begin(), extra.end());
    return std::make_pair(rec.scenario, overrides);
  };
  if (spec.own_seeds) {
    spec.replay_seeds.clear();
    for (const auto& file : spec.scenario_files)
      spec.replay_seeds.push_back(load_and_validate(file, {}, registry).scenario.seed);
  }
  if (spec.replays) {
    spec.replay_seeds.clear();
    for (std::size_t s = 0; s < spec.scenarios.size(); ++s) {
      try {
        const auto [file, overrides] = recorded(s, {});
        spec.replay_seeds.push_back(load_and_validate(file, overrides, registry).scenario.seed);
      } catch (const std::exception& e) {
        throw std::invalid_argument(spec.file + ": the recording " + spec.scenarios[s] +
                                    " cannot be replayed: " + e.what());
      }
    }
    for (const auto& set : spec.parameter_sets) {
      ParameterSet all = spec.fixed;
      all.insert(all.end(), set.begin(), set.end());
      for (const auto& kv : all)
        if (!replay_can_set(kv.first))
          throw std::invalid_argument(spec.file + ": " + kv.first + ": " + kReplayKeys);
    }
  }
  for (std::size_t p = 0; p < spec.parameter_sets.size(); ++p) {
    for (std::size_t s = 0; s < spec.scenarios.size(); ++s) {
      if (p != 0 && s != 0) continue;
      SweepRun r;
      r.scenario = spec.scenarios[s];
      r.parameters = spec.fixed;
      r.parameters.insert(r.parameters.end(), spec.parameter_sets[p].begin(),
                          spec.parameter_sets[p].end());
      auto overrides = r.overrides();
      if (!spec.replays)
        overrides.push_back("seed=" + std::to_string(spec.own_seeds ? spec.replay_seeds.at(s)
                                                                    : spec.seeds.front()));
      try {
        if (spec.replays) {
          const auto [file, all] = recorded(s, r.overrides());
          load_and_validate(file, all, registry);
        } else {
          load_and_validate(spec.scenario_files[s], overrides, registry);
        }
      } catch (const hal::ConfigError& e) {
        std::string m = spec.file + ": the run of " + r.scenario + " with " + r.parameters_json() +
                        " is refused:";
        for (const auto& i : e.issues()) m += "\n  " + i.str();
        throw std::invalid_argument(m);
      }
    }
  }
}

namespace {

double number_at(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return NAN;
    p = &(*p)[k];
  }
  return p->is_number() ? p->get<double>() : NAN;
}
std::string text_at(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

std::string last_line_of(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

// The row of a run that ended with wait status `status`.
RunRow row_of(const SweepRun& r, const std::string& dir, int status, double wall,
              const std::string& version) {
  RunRow row;
  row.key = r.key();
  row.scenario = r.scenario;
  row.seed = r.seed;
  row.parameters = r.parameters_json();
  row.version = version;
  row.report_dir = absolute(dir);
  row.wall_seconds = wall;
  row.metrics = "{}";
  if (WIFSIGNALED(status)) {
    row.exit_code = 128 + WTERMSIG(status);
    row.status = "crash";
    row.error = std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" +
                strsignal(WTERMSIG(status)) + ")";
  } else {
    row.exit_code = WEXITSTATUS(status);
    row.status = row.exit_code == 0 ? "pass" : row.exit_code == 1 ? "miss" : "error";
  }
  const fs::path report = fs::path(dir) / "report.json";
  std::ifstream in(report);
  if (in) {
    try {
      const auto j = nlohmann::json::parse(in);
      row.scenario_name = text_at(j, "scenario");
      row.pass = j.value("pass", false);
      if (row.error.empty()) row.error = text_at(j, "error");
      row.failed_stage = text_at(j, "failed_stage");
      row.fusion = text_at(j, "fusion");
      if (j.contains("metrics")) row.metrics = j["metrics"].dump();
      // A replay whose new parameters took it off the recording: its figures stop there.
      if (row.status == "miss" && j.contains("replay") && j["replay"].is_object() &&
          j["replay"].contains("not_replayed") && !j["replay"]["not_replayed"].empty())
        row.status = "partial";
      const auto& m = j.contains("metrics") ? j["metrics"] : nlohmann::json::object();
      row.reconstructed_max_mm = number_at(m, {"reconstructed", "max_mm"});
      row.executed_initial_max_mm = number_at(m, {"executed_initial", "max_mm"});
      row.executed_corrected_max_mm = number_at(m, {"executed_corrected", "max_mm"});
      row.executed_corrected_mean_mm = number_at(m, {"executed_corrected", "mean_mm"});
      row.orientation_mean_deg = number_at(m, {"orientation", "mean_deg"});
      row.compute_seconds = number_at(j, {"compute_seconds"});
      row.simulated_seconds = number_at(j, {"simulated_seconds"});
    } catch (const nlohmann::json::exception& e) {
      if (row.status == "pass" || row.status == "miss") row.status = "error";
      row.error = "its report " + report.string() + " is not JSON: " + e.what();
    }
  } else if (row.status == "pass" || row.status == "miss") {
    row.status = "error";
    row.error = "exit " + std::to_string(row.exit_code) + " but no report " + report.string();
  }
  // The exit status is the verdict (as for `tracetwin run`); the report must agree with it.
  if (row.status == "pass" && !row.pass) {
    row.status = "error";
    row.error = "exit 0 but the report says pass false";
  }
  if (row.status != "pass") row.pass = false;
  if ((row.status == "error" || row.status == "crash") && row.error.empty())
    row.error = last_line_of((fs::path(dir) / "run.log").string());
  return row;
}

std::string duration_text(double s) {
  if (!std::isfinite(s)) return "?";
  const auto total = static_cast<long>(std::lround(s));
  std::ostringstream o;
  if (total >= 3600) o << total / 3600 << "h";
  if (total >= 60) o << (total % 3600) / 60 << "m";
  o << total % 60 << "s";
  return o.str();
}

struct Child {
  pid_t pid = -1;
  SweepRun run;
  std::string dir;
  Clock::time_point start;
};

Child spawn(const SweepRun& r, const std::string& dir, const std::string& exe) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("sweep: cannot create " + dir + ": " + ec.message());
  std::vector<std::string> args{exe, "run"};
  if (r.replay) {
    args.insert(args.end(), {"--replay", r.scenario_file, "--out", dir});
  } else {
    args.insert(args.end(), {r.scenario_file, "--out", dir, "--seed", std::to_string(r.seed)});
  }
  for (const auto& o : r.overrides()) {
    args.push_back("--set");
    args.push_back(o);
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = (fs::path(dir) / "run.log").string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("sweep: fork failed: ") + strerror(errno));
  if (pid == 0) {
    // The run ends with the sweep, however the sweep ends.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int nul = open("/dev/null", O_RDONLY);
    if (fd < 0 || nul < 0) _exit(126);
    dup2(nul, 0);
    dup2(fd, 1);
    dup2(fd, 2);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return Child{pid, r, dir, Clock::now()};
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

int run_sweep(SweepSpec spec, SweepOptions o, std::ostream& progress) {
  if (o.db.empty()) o.db = default_db(spec);
  if (o.out_dir.empty()) o.out_dir = default_out(spec);
  if (o.jobs < 1) o.jobs = 1;
  validate_sweep(spec);
  const auto planned = shard_of(plan_runs(spec), o.shard);
  SweepDb db(o.db);
  const auto done = db.keys();
  std::vector<SweepRun> todo;
  for (const auto& r : planned)
    if (!done.count(r.key())) todo.push_back(r);
  const std::string label = "sweep " + spec.name +
                            (o.shard.count > 1 ? " shard " + std::to_string(o.shard.index) + "/" +
                                                     std::to_string(o.shard.count)
                                               : std::string());
  progress << label << ": " << planned.size() << " runs, " << planned.size() - todo.size()
           << " already in " << o.db << ", " << todo.size() << " to run on " << o.jobs
           << " worker(s)\n";

  // Runs side by side share the cores: a run's OpenMP workers would otherwise spin after each
  // parallel region (libgomp's default wait policy) on a core another run needs. Passive
  // workers sleep instead: the eight scenarios on 2 workers, 2 cores, 51 s -> 35 s. A policy the
  // user set is kept.
  if (o.jobs > 1) setenv("OMP_WAIT_POLICY", "passive", 0);
  StopSignals signals;
  std::vector<Child> children;
  std::map<std::string, std::size_t> tally;
  std::size_t next = 0, finished = 0;
  double wall_sum = 0.0;
  while (next < todo.size() || !children.empty()) {
    while (!g_stop && children.size() < o.jobs && next < todo.size()) {
      const auto& r = todo[next++];
      children.push_back(spawn(r, run_dir(o.out_dir, r), o.executable));
    }
    if (g_stop) {
      for (const auto& c : children) kill(c.pid, SIGTERM);
      for (const auto& c : children) waitpid(c.pid, nullptr, 0);
      progress << label << ": interrupted; " << children.size()
               << " run(s) in flight stopped, not stored; " << finished
               << " stored this time. Run the same command again to go on.\n";
      return 130;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("sweep: waitpid: ") + strerror(errno));
    }
    auto it = std::find_if(children.begin(), children.end(),
                           [&](const Child& c) { return c.pid == pid; });
    if (it == children.end()) continue;
    const double wall = std::chrono::duration<double>(Clock::now() - it->start).count();
    const RunRow row = row_of(it->run, it->dir, status, wall, o.version);
    db.insert(row);
    ++finished;
    ++tally[row.status];
    wall_sum += wall;
    const std::size_t left = todo.size() - finished;
    const double eta = wall_sum / static_cast<double>(finished) * static_cast<double>(left) /
                       static_cast<double>(std::min(o.jobs, std::max<std::size_t>(left, 1)));
    progress << label << ": " << planned.size() - todo.size() + finished << "/" << planned.size()
             << " · pass " << tally["pass"] << " · miss " << tally["miss"] << " · error "
             << tally["error"] + tally["crash"]
             << (tally["partial"] ? " · partial " + std::to_string(tally["partial"])
                                  : std::string())
             << " · ETA " << duration_text(left ? eta : 0.0) << " · " << row.scenario << " seed "
             << row.seed << " " << row.parameters << ": " << row.status;
    if (std::isfinite(row.executed_corrected_max_mm))
      progress << " (executed corrected max " << std::setprecision(3)
               << row.executed_corrected_max_mm << " mm)";
    if (!row.error.empty()) progress << " — " << row.error;
    progress << std::endl;
    children.erase(it);
  }
  progress << label << ": done, " << db.count() << " rows in " << o.db << "\n";
  return 0;
}

int merge_sweeps(const std::string& db_path, const std::vector<std::string>& parts,
                 std::ostream& out) {
  if (parts.empty()) throw std::invalid_argument("sweep merge needs the databases to merge");
  for (const auto& p : parts) {
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) throw std::runtime_error("sweep merge: no database " + p);
  }
  SweepDb db(db_path);
  for (const auto& p : parts) {
    const std::size_t n = db.merge_from(p);
    out << "sweep merge: " << n << " row(s) from " << p << "\n";
  }
  out << "sweep merge: " << db.count() << " rows in " << db_path << "\n";
  return 0;
}

int submit_slurm(SweepSpec spec, SweepOptions o, const SlurmOptions& slurm, std::ostream& out) {
  if (o.db.empty()) o.db = default_db(spec);
  if (o.out_dir.empty()) o.out_dir = default_out(spec);
  if (slurm.array_size < 1) throw std::invalid_argument("--array-size must be at least 1");
  validate_sweep(spec);
  const std::string dir = absolute((fs::path(o.out_dir) / "slurm").string());
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("sweep: cannot create " + dir + ": " + ec.message());
  const std::string n = std::to_string(slurm.array_size);
  const std::string exe = shell_quote(absolute(o.executable));
  const std::string spec_file = shell_quote(absolute(spec.file));
  const std::string out_dir = shell_quote(absolute(o.out_dir));
  const std::string jobs = std::to_string(std::max<std::size_t>(o.jobs, 1));
  const std::string array = dir + "/array.sbatch", merge = dir + "/merge.sbatch";
  {
    std::ofstream f(array);
    f << "#!/bin/bash\n"
      << "#SBATCH --job-name=tracetwin-" << spec.name << "\n"
      << "#SBATCH --array=1-" << n << "\n"
      << "#SBATCH --cpus-per-task=" << jobs << "\n"
      << "#SBATCH --output=" << dir << "/shard_%a.log\n"
      << "# Task K of the array runs shard K/" << n << " of the sweep into its own database.\n"
      << "exec " << exe << " sweep " << spec_file << " --shard \"${SLURM_ARRAY_TASK_ID}/" << n
      << "\" --jobs " << jobs << " --out " << out_dir << " --db " << shell_quote(dir)
      << "/shard_\"${SLURM_ARRAY_TASK_ID}\".sqlite\n";
    if (!f) throw std::runtime_error("sweep: cannot write " + array);
  }
  {
    std::ofstream f(merge);
    f << "#!/bin/bash\n"
      << "#SBATCH --job-name=tracetwin-" << spec.name << "-merge\n"
      << "#SBATCH --output=" << dir << "/merge.log\n"
      << "exec " << exe << " sweep merge --db " << shell_quote(absolute(o.db));
    for (std::size_t k = 1; k <= slurm.array_size; ++k)
      f << " " << shell_quote(dir + "/shard_" + std::to_string(k) + ".sqlite");
    f << "\n";
    if (!f) throw std::runtime_error("sweep: cannot write " + merge);
  }
  auto sbatch = [&](const std::string& args) {
    const std::string cmd =
        "sbatch --parsable --chdir=" + shell_quote(fs::current_path().string()) + " " + args +
        " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) throw std::runtime_error("sweep --slurm: cannot start sbatch");
    std::string text;
    char buf[512];
    while (fgets(buf, sizeof buf, p)) text += buf;
    const int st = pclose(p);
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
    return std::make_pair(rc, text);
  };
  const auto [rc1, id1] = sbatch(shell_quote(array));
  if (rc1 != 0) throw std::runtime_error("sweep --slurm: sbatch " + array + " failed: " + id1);
  const std::string array_id = id1.substr(0, id1.find(';'));
  out << "sweep " << spec.name << ": submitted array job " << array_id << " (" << n << " tasks, "
      << jobs << " worker(s) each; scripts in " << dir << ")\n";
  const auto [rc2, id2] =
      sbatch("--dependency=afterok:" + array_id + " --kill-on-invalid-dep=yes " +
             std::string(slurm.wait ? "--wait " : "") + shell_quote(merge));
  const std::string merge_id = id2.substr(0, id2.find_first_of(";\n"));
  if (slurm.wait) {
    out << "sweep " << spec.name << ": merge job " << merge_id << " ended with exit " << rc2
        << "; results in " << o.db << "\n";
    return rc2;
  }
  if (rc2 != 0) throw std::runtime_error("sweep --slurm: sbatch " + merge + " failed: " + id2);
  out << "sweep " << spec.name << ": submitted merge job " << merge_id << " (after " << array_id
      << " succeeds) into " << o.db << "\n";
  return 0;
}

}  // namespace tracetwin::tools
