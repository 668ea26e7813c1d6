// A sweep's results in SQLite: table `runs`, one row per finished run, keyed by the run
// (scenario | seed | parameters). A row is written only when its run has ended, in one
// transaction, so a sweep killed part-way leaves only whole rows and a re-run skips them.
// sqlite3.h stays in sweep_db.cpp.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace tracetwin::tools {

struct RunRow {
  std::string key;
  std::string scenario;       ///< as the spec names it
  std::string scenario_name;  ///< the scenario's `name:` (from its report; empty on a crash)
  std::uint64_t seed = 0;
  std::string parameters;  ///< JSON object
  /// pass; miss (a bound missed); partial (a replay stopped where its parameters change the
  /// devices' calls: figures up to there); error (exit 2); crash (a signal)
  std::string status;
  bool pass = false;
  int exit_code = 0;  ///< the run's exit status; 128 + N when signal N ended it
  std::string error;  ///< the report's error or the log's last line; empty when none
  std::string failed_stage;
  std::string metrics;  ///< the report's `metrics` object as JSON ("{}" without a report)
  std::string fusion;   ///< scan / path_only / ...
  // Headline metrics (NaN: not measured, stored as NULL).
  double reconstructed_max_mm = NAN;
  double executed_initial_max_mm = NAN;
  double executed_corrected_max_mm = NAN;
  double executed_corrected_mean_mm = NAN;
  double orientation_mean_deg = NAN;
  double compute_seconds = NAN;    ///< the pipeline's own compute (report.json)
  double simulated_seconds = NAN;  ///< cell time simulated
  double wall_seconds = NAN;       ///< the whole run, as the sweep timed it
  std::string version;             ///< tracetwin's version that made the row
  std::string report_dir;
};

class SweepDb {
 public:
  /// Opens (creating the file, its folder and the schema when missing) the database at `path`;
  /// throws std::runtime_error naming the file on any SQLite error.
  explicit SweepDb(const std::string& path);
  ~SweepDb();
  SweepDb(const SweepDb&) = delete;
  SweepDb& operator=(const SweepDb&) = delete;

  const std::string& path() const { return path_; }
  /// Keys of every run already stored.
  std::set<std::string> keys() const;
  /// Stores one run; a key already stored is an error (a run is never counted twice).
  void insert(const RunRow& row);
  /// Copies every row of the database at `other` whose key is not stored yet; returns how many
  /// were copied. A missing file or a file without a runs table is an error naming it.
  std::size_t merge_from(const std::string& other);
  std::size_t count() const;
  /// Every stored row, in the order stored.
  std::vector<RunRow> rows() const;

 private:
  struct Handle;
  std::unique_ptr<Handle> db_;
  std::string path_;
};

}  // namespace tracetwin::tools
