// Reading results: `tracetwin sweep report DB` (one HTML page over a sweep's runs) and
// `tracetwin compare A B` (two runs' report.json side by side).
#pragma once

#include <ostream>
#include <string>

namespace tracetwin::tools {

/// Writes `out_file` (default: the database's path with .html), a self-contained page (Plotly
/// inlined, as report.html): per scenario each headline metric against each parameter the
/// sweep varies; the pass rate per parameter set and scenario; the Pareto front of accuracy
/// (90th percentile of the executed corrected max, or the reconstructed max where no run was
/// executed) against compute per parameter set; the best and worst runs with links to their
/// report.html. Returns 0; throws naming the database on an error.
int write_sweep_report(const std::string& db, std::string out_file, std::ostream& out);

/// Prints the parameters and metrics in which two report.json (files or run folders) differ,
/// each with both values and B - A. Returns 0; throws naming a file that is missing or not JSON.
int compare_reports(const std::string& a, const std::string& b, std::ostream& out);

}  // namespace tracetwin::tools
