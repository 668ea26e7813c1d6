// `tracetwin sweep`: many `tracetwin run`s (scenarios × seeds × parameter sets) on local worker
// processes or a Slurm array, their results in one SQLite database (sweep_db.hpp).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "sweep_spec.hpp"

namespace tracetwin::tools {

struct SweepOptions {
  std::string db;       ///< default out/sweeps/<name>.sqlite
  std::string out_dir;  ///< each run's report folder goes below; default out/sweeps/<name>
  std::size_t jobs = 1;
  Shard shard;
  std::string executable;  ///< the tracetwin binary each run executes
  std::string version;
};

/// Checks the spec against its scenarios (every parameter set on the first scenario, every
/// scenario with the first set) and reads the recordings' seeds of a replay spec; throws
/// std::invalid_argument naming the spec, the run and each problem.
void validate_sweep(SweepSpec& spec);

/// Validates the spec's parameter sets against its scenarios (as `tracetwin check` would: a
/// key that does not exist or a bad value is an error before anything runs), then runs every
/// run of the shard not yet in the database, `jobs` at a time, each as a child process
/// `tracetwin run SCENARIO --seed S --set ... --out DIR` with its log in DIR/run.log, storing
/// one row as each ends. A run that fails or crashes is a row with its error; the sweep goes
/// on. Progress (done / failed / ETA) on `progress`. Returns 0 when every run of the shard
/// has a row, 130 when interrupted (SIGINT / SIGTERM: the runs in flight are stopped and not
/// stored). Throws on a bad spec (hal::ConfigError) or a database error.
int run_sweep(SweepSpec spec, SweepOptions options, std::ostream& progress);

/// `sweep merge --db OUT A.sqlite B.sqlite ...`: every row of the parts into OUT, each key
/// once. Returns 0; throws naming a part that is missing or not a sweep database.
int merge_sweeps(const std::string& db, const std::vector<std::string>& parts, std::ostream& out);

struct SlurmOptions {
  std::size_t array_size = 4;  ///< tasks of the array, one shard each
  bool wait = false;           ///< return when the merge job has ended (sbatch --wait)
};
/// Writes OUT/slurm/array.sbatch (an `sbatch --array=1-N` job: task K runs shard K/N into
/// OUT/slurm/shard_K.sqlite) and OUT/slurm/merge.sbatch (merges them into the database, after
/// every task succeeded: --dependency=afterok), submits both with sbatch and prints the job
/// ids. sbatch's own SBATCH_* environment (partition, account, ...) applies. Returns the merge
/// job's exit status with `wait`, else 0.
int submit_slurm(SweepSpec spec, SweepOptions options, const SlurmOptions& slurm,
                 std::ostream& out);

}  // namespace tracetwin::tools
