// `tracetwin ui`: the cell in a browser. A guided run (each step of the pipeline started from
// the page, the demonstrated path reviewed: accept or redo) or, with --train, operator
// training (attempts scored against the task's truth, stored per trainee). The page talks to
// the pipeline only through the server's WebSocket; the run is `tracetwin run`'s own
// (run_scenario), so its report.json is the one the CLI writes.
#pragma once

#include <string>
#include <vector>

namespace tracetwin::tools {

struct UiOptions {
  std::string scenario;                ///< the scenario file
  std::vector<std::string> overrides;  ///< --set / --seed, as for run
  std::string bind = "127.0.0.1";
  int port = 8080;
  bool train = false;
  std::string trainee = "trainee";  ///< --trainee: letters, digits, '_' and '-'
  std::string db;                   ///< attempts (SQLite); default OUT/training.sqlite
  std::string out_dir;              ///< default out/<scenario>_ui or out/<scenario>_train
  std::string assets_dir;           ///< the front end; default the build's or install's
  /// Simulated seconds per wall second while the operator demonstrates or pivots (a person
  /// watching or training sees it at the hand's pace); 0: as fast as the machine runs.
  /// The other stages always run as fast as they can.
  double speed = 1.0;
  std::string ready_file;  ///< written with the page's address once it listens
};

/// Serves the page while the process runs; an interrupt or a terminate signal ends it. Returns
/// 0, or 2 when it cannot start.
int run_ui(const UiOptions& options);

}  // namespace tracetwin::tools
