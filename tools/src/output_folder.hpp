// A run's output folder, written as one piece. Files are written into a staging folder inside
// it and moved into place by commit(); the previous run's outputs are removed before anything
// is written, so the folder never shows a report or a robot program from an earlier run
// beside (or instead of) this run's, whatever this run does.
#pragma once

#include <set>
#include <string>

namespace tracetwin::tools {

/// Removes what an earlier run wrote in dir: the files its manifest lists, and any report
/// (report.json, report.html) or program (TT_*.JBI, TT_*.csv) in any case. Nothing else of a
/// user's is touched.
void remove_previous_outputs(const std::string& dir);

/// A file's bytes; throws std::runtime_error naming the file when it cannot be read.
std::string file_bytes(const std::string& file);

class OutputFolder {
 public:
  /// Creates dir, removes the previous outputs, opens a fresh staging folder.
  explicit OutputFolder(std::string dir);
  ~OutputFolder();  ///< an uncommitted staging folder is removed
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Where to write the output `name` (a plain file name) before commit().
  std::string file(const std::string& name);
  /// Drops everything staged so far (a failed run keeps only what it writes afterwards).
  void discard();
  /// Moves every staged file into the folder and records them in its manifest.
  void commit();
  const std::string& dir() const { return dir_; }
  /// The names given out by file() so far.
  const std::set<std::string>& names() const { return names_; }

 private:
  std::string dir_, staging_;
  std::set<std::string> names_;
  bool committed_ = false;
};

}  // namespace tracetwin::tools
