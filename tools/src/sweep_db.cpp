#include "sweep_db.hpp"

#include <filesystem>
#include <stdexcept>

#include <sqlite3.h>

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {

// Every column of `runs` but its rowid, in the order insert() binds them.
constexpr const char* kColumns =
    "key, scenario, scenario_name, seed, parameters, status, pass, exit_code, error, "
    "failed_stage, metrics, fusion, reconstructed_max_mm, executed_initial_max_mm, "
    "executed_corrected_max_mm, executed_corrected_mean_mm, orientation_mean_deg, "
    "compute_seconds, simulated_seconds, wall_seconds, version, report_dir, finished_at";

constexpr const char* kSchema = R"(
CREATE TABLE IF NOT EXISTS runs (
  id INTEGER PRIMARY KEY,
  key TEXT NOT NULL UNIQUE,
  scenario TEXT NOT NULL,
  scenario_name TEXT,
  seed INTEGER NOT NULL,
  parameters TEXT NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('pass', 'miss', 'partial', 'error', 'crash')),
  pass INTEGER NOT NULL,
  exit_code INTEGER NOT NULL,
  error TEXT,
  failed_stage TEXT,
  metrics TEXT NOT NULL,
  fusion TEXT,
  reconstructed_max_mm REAL,
  executed_initial_max_mm REAL,
  executed_corrected_max_mm REAL,
  executed_corrected_mean_mm REAL,
  orientation_mean_deg REAL,
  compute_seconds REAL,
  simulated_seconds REAL,
  wall_seconds REAL,
  version TEXT NOT NULL,
  report_dir TEXT,
  finished_at TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS runs_scenario_seed ON runs (scenario, seed);
CREATE INDEX IF NOT EXISTS runs_parameters ON runs (parameters);
CREATE INDEX IF NOT EXISTS runs_status ON runs (status);
CREATE INDEX IF NOT EXISTS runs_executed_corrected_max ON runs (executed_corrected_max_mm);
)";

}  // namespace

struct SweepDb::Handle {
  sqlite3* db = nullptr;
  ~Handle() {
    if (db) sqlite3_close(db);
  }
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw std::runtime_error("sweep database " + path + ": " + what + ": " +
                             (db ? sqlite3_errmsg(db) : "cannot open"));
  }
  void exec(const std::string& path, const std::string& sql) const {
    char* msg = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &msg) != SQLITE_OK) {
      const std::string m = msg ? msg : "?";
      sqlite3_free(msg);
      throw std::runtime_error("sweep database " + path + ": " + m);
    }
  }
};

namespace {
struct Statement {
  sqlite3_stmt* s = nullptr;
  ~Statement() { sqlite3_finalize(s); }
};
}  // namespace

SweepDb::SweepDb(const std::string& path) : db_(std::make_unique<Handle>()), path_(path) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (sqlite3_open_v2(path.c_str(), &db_->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                      nullptr) != SQLITE_OK)
    db_->fail(path, "cannot open");
  // Another process (a merge, an sqlite3 shell) may hold the file briefly.
  sqlite3_busy_timeout(db_->db, 30000);
  db_->exec(path, kSchema);
}

SweepDb::~SweepDb() = default;

std::set<std::string> SweepDb::keys() const {
  Statement st;
  if (sqlite3_prepare_v2(db_->db, "SELECT key FROM runs", -1, &st.s, nullptr) != SQLITE_OK)
    db_->fail(path_, "reading the runs");
  std::set<std::string> out;
  int rc = 0;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW)
    out.insert(reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0)));
  if (rc != SQLITE_DONE) db_->fail(path_, "reading the runs");
  return out;
}

std::size_t SweepDb::count() const {
  Statement st;
  if (sqlite3_prepare_v2(db_->db, "SELECT count(*) FROM runs", -1, &st.s, nullptr) != SQLITE_OK ||
      sqlite3_step(st.s) != SQLITE_ROW)
    db_->fail(path_, "counting the runs");
  return static_cast<std::size_t>(sqlite3_column_int64(st.s, 0));
}

std::vector<RunRow> SweepDb::rows() const {
  Statement st;
  const std::string sql = std::string("SELECT ") + kColumns + " FROM runs ORDER BY id";
  if (sqlite3_prepare_v2(db_->db, sql.c_str(), -1, &st.s, nullptr) != SQLITE_OK)
    db_->fail(path_, "reading the runs");
  std::vector<RunRow> out;
  int rc = 0;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
    int i = 0;
    auto text = [&] {
      const auto* t = sqlite3_column_text(st.s, i++);
      return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
    };
    auto real = [&] {
      const int k = i++;
      return sqlite3_column_type(st.s, k) == SQLITE_NULL ? NAN : sqlite3_column_double(st.s, k);
    };
    auto integer = [&] { return sqlite3_column_int64(st.s, i++); };
    RunRow r;
    r.key = text();
    r.scenario = text();
    r.scenario_name = text();
    r.seed = static_cast<std::uint64_t>(integer());
    r.parameters = text();
    r.status = text();
    r.pass = integer() != 0;
    r.exit_code = static_cast<int>(integer());
    r.error = text();
    r.failed_stage = text();
    r.metrics = text();
    r.fusion = text();
    r.reconstructed_max_mm = real();
    r.executed_initial_max_mm = real();
    r.executed_corrected_max_mm = real();
    r.executed_corrected_mean_mm = real();
    r.orientation_mean_deg = real();
    r.compute_seconds = real();
    r.simulated_seconds = real();
    r.wall_seconds = real();
    r.version = text();
    r.report_dir = text();
    out.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) db_->fail(path_, "reading the runs");
  return out;
}

void SweepDb::insert(const RunRow& r) {
  Statement st;
  const std::string sql = std::string("INSERT INTO runs (") + kColumns +
                          ") VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,"
                          "strftime('%Y-%m-%dT%H:%M:%fZ','now'))";
  if (sqlite3_prepare_v2(db_->db, sql.c_str(), -1, &st.s, nullptr) != SQLITE_OK)
    db_->fail(path_, "preparing a row");
  int i = 0;
  auto text = [&](const std::string& v, bool null_if_empty = false) {
    ++i;
    if (null_if_empty && v.empty())
      sqlite3_bind_null(st.s, i);
    else
      sqlite3_bind_text(st.s, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  };
  auto real = [&](double v) {
    ++i;
    if (std::isfinite(v))
      sqlite3_bind_double(st.s, i, v);
    else
      sqlite3_bind_null(st.s, i);
  };
  auto integer = [&](std::int64_t v) { sqlite3_bind_int64(st.s, ++i, v); };
  text(r.key);
  text(r.scenario);
  text(r.scenario_name, true);
  integer(static_cast<std::int64_t>(r.seed));
  text(r.parameters);
  text(r.status);
  integer(r.pass ? 1 : 0);
  integer(r.exit_code);
  text(r.error, true);
  text(r.failed_stage, true);
  text(r.metrics.empty() ? "{}" : r.metrics);
  text(r.fusion, true);
  real(r.reconstructed_max_mm);
  real(r.executed_initial_max_mm);
  real(r.executed_corrected_max_mm);
  real(r.executed_corrected_mean_mm);
  real(r.orientation_mean_deg);
  real(r.compute_seconds);
  real(r.simulated_seconds);
  real(r.wall_seconds);
  text(r.version);
  text(r.report_dir, true);
  if (sqlite3_step(st.s) != SQLITE_DONE) db_->fail(path_, "storing the run " + r.key);
}

std::size_t SweepDb::merge_from(const std::string& other) {
  std::error_code ec;
  if (!fs::is_regular_file(other, ec))
    throw std::runtime_error("sweep merge: no database " + other);
  Statement attach;
  if (sqlite3_prepare_v2(db_->db, "ATTACH DATABASE ? AS part", -1, &attach.s, nullptr) != SQLITE_OK)
    db_->fail(path_, "attaching " + other);
  sqlite3_bind_text(attach.s, 1, other.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(attach.s) != SQLITE_DONE) db_->fail(path_, "attaching " + other);
  const auto before = sqlite3_total_changes(db_->db);
  try {
    db_->exec(path_, std::string("INSERT OR IGNORE INTO main.runs (") + kColumns + ") SELECT " +
                         kColumns + " FROM part.runs ORDER BY id");
  } catch (const std::exception& e) {
    db_->exec(path_, "DETACH DATABASE part");
    throw std::runtime_error("sweep merge: " + other + " is not a sweep database (" + e.what() +
                             ")");
  }
  const auto copied = sqlite3_total_changes(db_->db) - before;
  db_->exec(path_, "DETACH DATABASE part");
  return static_cast<std::size_t>(copied);
}

}  // namespace tracetwin::tools
