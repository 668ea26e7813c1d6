#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/types.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace tracetwin::hal {

namespace fs = std::filesystem;

std::string ConfigIssue::str() const {
  std::ostringstream s;
  s << file;
  if (line > 0) s << ':' << line << ':' << column;
  s << ": ";
  if (!field.empty()) s << field << ": ";
  s << message;
  return s.str();
}

namespace {
std::string join_issues(const std::vector<ConfigIssue>& issues) {
  std::string out;
  for (const auto& i : issues) {
    if (!out.empty()) out += '\n';
    out += i.str();
  }
  return out;
}
// Every mapping's keys must be plain scalars and appear once: yaml-cpp keeps both of a
// duplicated key and a lookup silently returns one of them.
void check_keys(const YAML::Node& n, const std::string& file, std::vector<ConfigIssue>& out) {
  if (n.IsSequence()) {
    for (const auto& e : n) check_keys(e, file, out);
    return;
  }
  if (!n.IsMap()) return;
  std::map<std::string, int> seen;  // key -> its first line
  for (const auto& kv : n) {
    const YAML::Mark m = kv.first.Mark();
    if (!kv.first.IsScalar()) {
      out.push_back({file, m.line + 1, m.column + 1, "",
                     "a key must be a plain name, not a list or a mapping"});
      continue;
    }
    const std::string k = kv.first.Scalar();
    const auto [it, fresh] = seen.emplace(k, m.line + 1);
    if (!fresh) {
      out.push_back({file, m.line + 1, m.column + 1, k,
                     "duplicate key: already given on line " + std::to_string(it->second)});
    }
    check_keys(kv.second, file, out);
  }
}
}  // namespace

ConfigError::ConfigError(std::vector<ConfigIssue> issues)
    : std::runtime_error(join_issues(issues)), issues_(std::move(issues)) {}

void ConfigDiagnostics::throw_if_any() const {
  if (!issues_.empty()) throw ConfigError(issues_);
}

// State shared by all sections of one file.
struct FileState {
  std::string file;
  std::string directory;
  std::shared_ptr<ConfigDiagnostics> diagnostics;
  // dotted paths set by an override → where it came from ("--set", or an overlay's file)
  std::map<std::string, std::string> overridden;
};

struct ConfigSection::Impl {
  std::shared_ptr<FileState> state;
  YAML::Node node;  // a mapping, or null for an absent section
  std::string path;
  std::shared_ptr<std::set<std::string>> used = std::make_shared<std::set<std::string>>();

  std::string field(std::string_view key) const {
    if (path.empty()) return std::string(key);
    if (key.empty()) return path;
    return path + "." + std::string(key);
  }

  void issue(const YAML::Node& at, std::string_view key, const std::string& message) const {
    ConfigIssue i;
    const std::string f = field(key);
    i.field = f;
    i.message = message;
    const std::string* source = nullptr;
    for (const auto& [o, from] : state->overridden) {
      if (f == o || f.rfind(o + ".", 0) == 0 || o.rfind(f + ".", 0) == 0) source = &from;
    }
    if (source && !key.empty()) {
      i.file = *source;
    } else {
      i.file = state->file;
      const YAML::Mark m = at.IsDefined() ? at.Mark() : YAML::Mark::null_mark();
      if (m.line >= 0) {
        i.line = m.line + 1;
        i.column = m.column + 1;
      }
    }
    state->diagnostics->add(std::move(i));
  }

  // The value at key, marking it read; an undefined node when absent.
  YAML::Node get(std::string_view key) const {
    used->insert(std::string(key));
    if (!node || !node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    YAML::Node v = node[std::string(key)];
    return v;
  }

  bool present(const YAML::Node& v) const { return v.IsDefined() && !v.IsNull(); }

  // The node's text as the user wrote it, for messages.
  static std::string shown(const YAML::Node& v) {
    if (v.IsScalar()) return "'" + v.Scalar() + "'";
    if (v.IsSequence()) return "a list";
    if (v.IsMap()) return "a mapping";
    return "nothing";
  }
};

ConfigSection::ConfigSection(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigSection::~ConfigSection() = default;

ConfigSection::ConfigSection() : impl_(std::make_shared<Impl>()) {
  impl_->state = std::make_shared<FileState>();
  impl_->state->file = "(no file)";
  impl_->state->directory = ".";
  impl_->state->diagnostics = std::make_shared<ConfigDiagnostics>();
}

ConfigSection ConfigSection::load_string(const std::string& text, const std::string& name,
                                         std::shared_ptr<ConfigDiagnostics> diagnostics) {
  auto state = std::make_shared<FileState>();
  state->file = name;
  state->directory = fs::path(name).parent_path().string();
  if (state->directory.empty()) state->directory = ".";
  state->diagnostics = diagnostics ? diagnostics : std::make_shared<ConfigDiagnostics>();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    ConfigIssue i{name, e.mark.line + 1, e.mark.column + 1, "", "not valid YAML: " + e.msg};
    throw ConfigError({i});
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  std::vector<ConfigIssue> key_issues;
  check_keys(root, name, key_issues);
  if (!key_issues.empty()) throw ConfigError(key_issues);
  if (!root.IsMap()) {
    throw ConfigError({ConfigIssue{name, root.Mark().line + 1, root.Mark().column + 1, "",
                                   "the top level must be a mapping of keys to values"}});
  }
  auto impl = std::make_shared<Impl>();
  impl->state = state;
  impl->node.reset(root);
  return ConfigSection(impl);
}

ConfigSection ConfigSection::load_file(const std::string& path,
                                       std::shared_ptr<ConfigDiagnostics> diagnostics) {
  std::ifstream in(path);
  if (!in) {
    throw ConfigError({ConfigIssue{path, 0, 0, "", "cannot open the file (does it exist?)"}});
  }
  std::stringstream buf;
  buf << in.rdbuf();
  return load_string(buf.str(), path, std::move(diagnostics));
}

namespace {
void overlay_leaves(const YAML::Node& n, const std::string& prefix, std::vector<std::string>& out) {
  for (const auto& kv : n) {
    const std::string key = prefix + kv.first.Scalar();
    if (kv.second.IsMap() && kv.second.size() > 0) {
      overlay_leaves(kv.second, key + ".", out);
    } else {
      YAML::Emitter e;
      e << YAML::Flow << kv.second;
      out.push_back(key + "=" + e.c_str());
    }
  }
}
}  // namespace

std::vector<std::string> overlay_assignments(const std::string& file) {
  auto diag = std::make_shared<ConfigDiagnostics>();
  ConfigSection::load_file(file, diag);  // a file that cannot be read or parsed, named
  std::vector<std::string> out;
  overlay_leaves(YAML::LoadFile(file), "", out);
  return out;
}

void ConfigSection::apply_override(const std::string& assignment, const std::string& source) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError({ConfigIssue{source, 0, 0, assignment,
                                   "expected KEY=VALUE, e.g. pipeline.resample_mm=1.0"}});
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ks(key);
  for (std::string p; std::getline(ks, p, '.');) {
    if (p.empty()) {
      throw ConfigError({ConfigIssue{source, 0, 0, key, "empty component in the dotted key"}});
    }
    parts.push_back(p);
  }
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::ParserException& e) {
    throw ConfigError({ConfigIssue{source, 0, 0, key, "value is not valid YAML: " + e.msg}});
  }
  YAML::Node cur;
  cur.reset(impl_->node);
  std::string walked;
  for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
    walked += (walked.empty() ? "" : ".") + parts[k];
    YAML::Node next = cur[parts[k]];
    if (!next.IsDefined() || next.IsNull()) {
      cur[parts[k]] = YAML::Node(YAML::NodeType::Map);
      next = cur[parts[k]];
    } else if (!next.IsMap()) {
      throw ConfigError({ConfigIssue{source, 0, 0, walked,
                                     "is not a section, so it has no key '" + parts[k + 1] + "'"}});
    }
    YAML::Node tmp;
    tmp.reset(next);
    cur.reset(tmp);
  }
  cur[parts.back()] = parsed;
  impl_->state->overridden[key] = source;
}

const std::string& ConfigSection::file() const {
  return impl_->state->file;
}
const std::string& ConfigSection::directory() const {
  return impl_->state->directory;
}
const std::string& ConfigSection::path() const {
  return impl_->path;
}
std::shared_ptr<ConfigDiagnostics> ConfigSection::diagnostics() const {
  return impl_->state->diagnostics;
}

bool ConfigSection::has(std::string_view key) const {
  if (!impl_->node || !impl_->node.IsMap()) return false;
  const YAML::Node v = impl_->node[std::string(key)];
  return v.IsDefined() && !v.IsNull();
}

std::vector<std::string> ConfigSection::keys() const {
  std::vector<std::string> out;
  if (!impl_->node || !impl_->node.IsMap()) return out;
  for (const auto& kv : impl_->node) out.push_back(kv.first.as<std::string>());
  return out;
}

namespace {
bool parse_double(const YAML::Node& v, double& out) {
  if (!v.IsScalar()) return false;
  try {
    out = v.as<double>();
  } catch (const YAML::Exception&) {
    return false;
  }
  return std::isfinite(out);
}

std::string range_text(double min, double max) {
  std::ostringstream s;
  if (std::isinf(min) && std::isinf(max)) return "a finite number";
  if (std::isinf(max)) {
    s << "a number >= " << min;
  } else if (std::isinf(min)) {
    s << "a number <= " << max;
  } else {
    s << "a number in [" << min << ", " << max << "]";
  }
  return s.str();
}
}  // namespace

double ConfigSection::number(std::string_view key, double def, double min, double max) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  double x = 0.0;
  if (!parse_double(v, x)) {
    impl_->issue(v, key, "expected " + range_text(min, max) + ", got " + Impl::shown(v));
    return def;
  }
  if (x < min || x > max) {
    std::ostringstream s;
    s << "expected " << range_text(min, max) << ", got " << x;
    impl_->issue(v, key, s.str());
    return def;
  }
  return x;
}

double ConfigSection::required_number(std::string_view key, double min, double max) {
  if (!has(key)) {
    impl_->issue(impl_->node, key, "is required: expected " + range_text(min, max));
    impl_->used->insert(std::string(key));
    return std::isfinite(min) ? min : 0.0;
  }
  return number(key, std::isfinite(min) ? min : 0.0, min, max);
}

std::int64_t ConfigSection::integer(std::string_view key, std::int64_t def, std::int64_t min,
                                    std::int64_t max) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  std::int64_t x = 0;
  bool ok = v.IsScalar();
  if (ok) {
    try {
      x = v.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      ok = false;
    }
  }
  if (!ok) {
    impl_->issue(v, key, "expected a whole number, got " + Impl::shown(v));
    return def;
  }
  if (x < min || x > max) {
    impl_->issue(v, key,
                 "expected a whole number in [" + std::to_string(min) + ", " + std::to_string(max) +
                     "], got " + std::to_string(x));
    return def;
  }
  return x;
}

std::uint64_t ConfigSection::unsigned_integer(std::string_view key, std::uint64_t def) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  bool ok = v.IsScalar() && !v.Scalar().empty() && v.Scalar()[0] != '-';
  std::uint64_t x = 0;
  if (ok) {
    try {
      x = v.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      ok = false;
    }
  }
  if (!ok) {
    impl_->issue(v, key, "expected a non-negative whole number, got " + Impl::shown(v));
    return def;
  }
  return x;
}

bool ConfigSection::boolean(std::string_view key, bool def) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  if (v.IsScalar()) {
    const std::string& s = v.Scalar();
    if (s == "true") return true;
    if (s == "false") return false;
  }
  impl_->issue(v, key, "expected true or false, got " + Impl::shown(v));
  return def;
}

std::string ConfigSection::text(std::string_view key, const std::string& def) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  if (!v.IsScalar()) {
    impl_->issue(v, key, "expected a text value, got " + Impl::shown(v));
    return def;
  }
  return v.Scalar();
}

std::string ConfigSection::required_text(std::string_view key) {
  if (!has(key)) {
    impl_->used->insert(std::string(key));
    impl_->issue(impl_->node, key, "is required: expected a text value");
    return {};
  }
  return text(key, {});
}

std::string ConfigSection::choice(std::string_view key, const std::string& def,
                                  const std::vector<std::string>& allowed) {
  const YAML::Node v = impl_->get(key);
  const std::string s = text(key, def);
  for (const auto& a : allowed) {
    if (a == s) return s;
  }
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  impl_->issue(v, key, "expected one of {" + list + "}, got '" + s + "'");
  return def;
}

std::string ConfigSection::existing_file(std::string_view key, const std::string& def) {
  const YAML::Node v = impl_->get(key);
  const std::string s = text(key, def);
  if (s.empty()) {
    impl_->issue(v, key, "expected a file path");
    return s;
  }
  fs::path p(s);
  if (p.is_relative()) p = fs::path(impl_->state->directory) / p;
  p = p.lexically_normal();
  if (!fs::is_regular_file(p)) {
    impl_->issue(v, key,
                 "file not found: " + p.string() +
                     " (relative paths are resolved "
                     "against the folder of " +
                     impl_->state->file + ")");
  }
  return p.string();
}

Eigen::Vector3d ConfigSection::vector3(std::string_view key, const Eigen::Vector3d& def) {
  const std::vector<double> v = numbers(key, {def.x(), def.y(), def.z()});
  if (v.size() != 3) {
    impl_->issue(impl_->get(key), key,
                 "expected a list of 3 numbers, got " + std::to_string(v.size()));
    return def;
  }
  return {v[0], v[1], v[2]};
}

Eigen::Vector2d ConfigSection::vector2(std::string_view key, const Eigen::Vector2d& def,
                                       double max_abs) {
  const std::vector<double> v = numbers(key, {def.x(), def.y()});
  if (v.size() != 2) {
    impl_->issue(impl_->get(key), key,
                 "expected a list of 2 numbers, got " + std::to_string(v.size()));
    return def;
  }
  if (std::abs(v[0]) > max_abs || std::abs(v[1]) > max_abs) {
    std::ostringstream m;
    m << "expected both within ±" << max_abs << ", got [" << v[0] << ", " << v[1] << "]";
    impl_->issue(impl_->get(key), key, m.str());
    return def;
  }
  return {v[0], v[1]};
}

std::vector<double> ConfigSection::numbers(std::string_view key, const std::vector<double>& def) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  if (!v.IsSequence()) {
    impl_->issue(v, key, "expected a list of numbers like [1, 2, 3], got " + Impl::shown(v));
    return def;
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    double x = 0.0;
    if (!parse_double(v[i], x)) {
      impl_->issue(v[i], std::string(key) + "[" + std::to_string(i) + "]",
                   "expected a finite number, got " + Impl::shown(v[i]));
      return def;
    }
    out.push_back(x);
  }
  return out;
}

std::vector<std::string> ConfigSection::texts(std::string_view key,
                                              const std::vector<std::string>& def) {
  const YAML::Node v = impl_->get(key);
  if (!impl_->present(v)) return def;
  if (!v.IsSequence()) {
    impl_->issue(v, key, "expected a list like [a, b, c], got " + Impl::shown(v));
    return def;
  }
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].IsScalar()) {
      impl_->issue(v[i], std::string(key) + "[" + std::to_string(i) + "]",
                   "expected a single value, got " + Impl::shown(v[i]));
      return def;
    }
    out.push_back(v[i].Scalar());
  }
  return out;
}

ConfigSection ConfigSection::section(std::string_view key) {
  const YAML::Node v = impl_->get(key);
  auto impl = std::make_shared<Impl>();
  impl->state = impl_->state;
  impl->path = impl_->field(key);
  if (impl_->present(v)) {
    if (!v.IsMap()) {
      impl_->issue(v, key,
                   "expected a section (a mapping of keys to values), got " + Impl::shown(v));
    } else {
      impl->node.reset(v);
    }
  }
  return ConfigSection(impl);
}

std::vector<ConfigSection> ConfigSection::sections(std::string_view key) {
  const YAML::Node v = impl_->get(key);
  std::vector<ConfigSection> out;
  if (!impl_->present(v)) return out;
  if (!v.IsSequence()) {
    impl_->issue(v, key, "expected a list of sections, got " + Impl::shown(v));
    return out;
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    auto impl = std::make_shared<Impl>();
    impl->state = impl_->state;
    impl->path = impl_->field(key) + "[" + std::to_string(i) + "]";
    if (!v[i].IsMap()) {
      impl_->issue(v[i], std::string(key) + "[" + std::to_string(i) + "]",
                   "expected a section (a mapping of keys to values), got " + Impl::shown(v[i]));
    } else {
      impl->node.reset(v[i]);
    }
    out.push_back(ConfigSection(impl));
  }
  return out;
}

void ConfigSection::error(std::string_view key, const std::string& message) const {
  // reset() rebinds; YAML::Node's operator= would overwrite the referenced node's value.
  YAML::Node at;
  at.reset(impl_->node);
  if (!key.empty() && impl_->node && impl_->node.IsMap()) {
    const YAML::Node v = impl_->node[std::string(key)];
    if (v.IsDefined()) at.reset(v);
  }
  impl_->issue(at, key, message);
}

void ConfigSection::finish() const {
  if (!impl_->node || !impl_->node.IsMap()) return;
  std::vector<std::string> known(impl_->used->begin(), impl_->used->end());
  for (const auto& kv : impl_->node) {
    const std::string k = kv.first.as<std::string>();
    if (impl_->used->count(k)) continue;
    std::string msg = "unknown key '" + k + "'";
    if (!known.empty()) {
      std::string list;
      for (const auto& a : known) list += (list.empty() ? "" : ", ") + a;
      msg += " (expected one of: " + list + ")";
    }
    ConfigIssue i;
    i.field = impl_->field(k);
    i.message = msg;
    i.file = impl_->state->file;
    const auto source = impl_->state->overridden.find(i.field);
    if (source != impl_->state->overridden.end()) {
      i.file = source->second;
    } else if (kv.first.Mark().line >= 0) {
      i.line = kv.first.Mark().line + 1;
      i.column = kv.first.Mark().column + 1;
    }
    impl_->state->diagnostics->add(std::move(i));
  }
}

void read_intrinsics(ConfigSection& s, CameraIntrinsics& in) {
  in.width = static_cast<int>(s.integer("width", in.width, 16, 4096));
  in.height = static_cast<int>(s.integer("height", in.height, 16, 4096));
  in.fx = s.number("fx", in.fx, 1.0, 1e5);
  in.fy = s.number("fy", in.fx, 1.0, 1e5);
  in.cx = s.number("cx", 0.5 * in.width - 0.5, 0.0, static_cast<double>(in.width));
  in.cy = s.number("cy", 0.5 * in.height - 0.5, 0.0, static_cast<double>(in.height));
  in.min_depth_m = s.number("min_depth_m", in.min_depth_m, 0.0, 100.0);
  in.max_depth_m = s.number("max_depth_m", in.max_depth_m, 0.0, 100.0);
  if (in.max_depth_m <= in.min_depth_m)
    s.error("max_depth_m", "expected max_depth_m > min_depth_m");
}

}  // namespace tracetwin::hal
