// Reading scenario and hardware config files (YAML) with exact error locations.
//
// A ConfigSection is one YAML mapping. Every key a loader reads is marked; finish() reports
// every key nobody read, so a misspelled key is an error, never silently ignored. Problems are
// collected in a shared ConfigDiagnostics so one `tracetwin check` lists all of them; each
// names the file, line, column and the dotted field, and says what was expected.
// yaml-cpp stays inside config.cpp.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace tracetwin::hal {

struct ConfigIssue {
  std::string file;         ///< the config file, or "--set" for a command-line override
  int line = 0;             ///< 1-based; 0 when unknown
  int column = 0;           ///< 1-based; 0 when unknown
  std::string field;        ///< dotted path, e.g. "pipeline.resample_mm"
  std::string message;      ///< what is wrong and what was expected
  std::string str() const;  ///< "file:line:col: field: message"
};

class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<ConfigIssue> issues);
  const std::vector<ConfigIssue>& issues() const { return issues_; }

 private:
  std::vector<ConfigIssue> issues_;
};

class ConfigDiagnostics {
 public:
  void add(ConfigIssue issue) { issues_.push_back(std::move(issue)); }
  bool empty() const { return issues_.empty(); }
  const std::vector<ConfigIssue>& issues() const { return issues_; }
  /// Throws ConfigError with every issue collected so far, if there is any.
  void throw_if_any() const;

 private:
  std::vector<ConfigIssue> issues_;
};

class ConfigSection {
 public:
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  /// Parses `path`. A file that cannot be read or is not valid YAML throws ConfigError
  /// naming the file (and the line for a syntax error). The top level must be a mapping.
  static ConfigSection load_file(const std::string& path,
                                 std::shared_ptr<ConfigDiagnostics> diagnostics);
  /// Parses YAML text; `name` stands for the file in messages.
  static ConfigSection load_string(const std::string& text, const std::string& name,
                                   std::shared_ptr<ConfigDiagnostics> diagnostics);

  /// Applies a command-line override "a.b.c=value" to this (root) section before it is read.
  /// The value is parsed as YAML. Whether the key exists is checked when its section is read,
  /// exactly as for a key in the file.
  /// `source` names where the assignment came from in messages (an overlay file's name).
  void apply_override(const std::string& assignment, const std::string& source = "--set");

  const std::string& file() const;
  /// Directory of the file, for resolving relative paths.
  const std::string& directory() const;
  /// Dotted path of this section ("" for the root).
  const std::string& path() const;
  std::shared_ptr<ConfigDiagnostics> diagnostics() const;

  bool has(std::string_view key) const;
  std::vector<std::string> keys() const;

  /// Typed reads. A missing key gives the default; a present key of the wrong type or out of
  /// range is an issue (the default is returned so reading can go on and find more issues).
  double number(std::string_view key, double def, double min = -kInf, double max = kInf);
  /// As number(), but the key must be present.
  double required_number(std::string_view key, double min = -kInf, double max = kInf);
  std::int64_t integer(std::string_view key, std::int64_t def,
                       std::int64_t min = std::numeric_limits<std::int64_t>::min(),
                       std::int64_t max = std::numeric_limits<std::int64_t>::max());
  std::uint64_t unsigned_integer(std::string_view key, std::uint64_t def);
  bool boolean(std::string_view key, bool def);
  std::string text(std::string_view key, const std::string& def);
  std::string required_text(std::string_view key);
  /// A string that must be one of `allowed`.
  std::string choice(std::string_view key, const std::string& def,
                     const std::vector<std::string>& allowed);
  /// A path resolved against the file's directory; it must name an existing file.
  std::string existing_file(std::string_view key, const std::string& def);
  Eigen::Vector3d vector3(std::string_view key, const Eigen::Vector3d& def);
  /// A list of exactly 2 numbers, each within ±max_abs.
  Eigen::Vector2d vector2(std::string_view key, const Eigen::Vector2d& def, double max_abs);
  std::vector<double> numbers(std::string_view key, const std::vector<double>& def);
  /// A list of scalars (numbers, booleans or words), each as its YAML text.
  std::vector<std::string> texts(std::string_view key, const std::vector<std::string>& def);

  /// The nested mapping at `key`; an empty section (all defaults) when the key is absent.
  ConfigSection section(std::string_view key);
  /// A sequence of mappings at `key` (empty when absent).
  std::vector<ConfigSection> sections(std::string_view key);

  /// Records a validation problem at `key` (or at this section when key is empty).
  void error(std::string_view key, const std::string& message) const;

  /// Reports every key of this mapping that was not read. Call after reading a section.
  void finish() const;

  /// An empty section with its own diagnostics: every read gives the default.
  ConfigSection();
  ConfigSection(const ConfigSection&) = default;
  ConfigSection& operator=(const ConfigSection&) = default;
  ~ConfigSection();

 private:
  struct Impl;
  explicit ConfigSection(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

/// The leaves of a YAML overlay file (nested mappings, e.g. `pipeline: {fusion: {alpha: 0.2}}`)
/// as `--set` assignments ("pipeline.fusion.alpha=0.2"), in file order. Throws ConfigError
/// naming the file (and line) when it cannot be read, is not YAML or not a mapping.
std::vector<std::string> overlay_assignments(const std::string& file);

struct CameraIntrinsics;
/// A depth camera's `width height fx fy cx cy min_depth_m max_depth_m` (cx, cy default to the
/// image centre; max_depth_m must exceed min_depth_m), over the values in `k`.
void read_intrinsics(ConfigSection& s, CameraIntrinsics& k);

}  // namespace tracetwin::hal
