// The two walkers of a parameter list: Loader reads each key from the scenario's section,
// Lister lists it with its value, range, unit and meaning. A list is a function template over
// the walker (params.cpp: `pipeline:`, pipeline_setup.cpp: `calibration:`), so that what is
// read and what is documented are one list. Internal to core/src.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/core/params.hpp"
#include "tracetwin/hal/config.hpp"
#include "tracetwin/hal/rotation.hpp"

namespace tracetwin::core::detail {

constexpr double kDeg = 180.0 / M_PI;

// Reads each parameter from a section; section() and end() nest.
class Loader {
 public:
  explicit Loader(hal::ConfigSection root) { stack_.push_back(std::move(root)); }
  void section(const char* name) { stack_.push_back(at().section(name)); }
  void end() {
    at().finish();
    stack_.pop_back();
  }
  bool given(const char* key) const { return stack_.back().has(key); }
  void length(const char* key, double& si, double lo, double hi, const char*, const char*) {
    si = 1e-3 * at().number(key, 1e3 * si, lo, hi);
  }
  void length_or_auto(const char* key, double& si, double lo, double hi, const char*) {
    si = 1e-3 * at().number(key, 1e3 * si, lo, hi);
  }
  void angle(const char* key, double& rad, double lo, double hi, const char*) {
    rad = at().number(key, kDeg * rad, lo, hi) / kDeg;
  }
  void number(const char* key, double& x, double lo, double hi, const char*, const char*) {
    x = at().number(key, x, lo, hi);
  }
  void integer(const char* key, int& x, int lo, int hi, const char*) {
    x = static_cast<int>(at().integer(key, x, lo, hi));
  }
  void boolean(const char* key, bool& x, const char*) { x = at().boolean(key, x); }
  void choice(const char* key, std::string& x, const std::vector<std::string>& allowed,
              const char*) {
    x = at().choice(key, x, allowed);
  }
  void text(const char* key, std::string& x, const char*) { x = at().text(key, x); }
  // A file that must exist (relative to the scenario's folder); empty when not given.
  void file(const char* key, std::string& path, const char*) {
    if (at().has(key)) path = at().existing_file(key, "");
  }
  // [x, y, z] in mm.
  void position(const char* key, Eigen::Vector3d& m, const char*) {
    m = 1e-3 * at().vector3(key, 1e3 * m);
  }
  // [x, y, z] in mm, or absent: measured in the run.
  void optional_position(const char* key, std::optional<Eigen::Vector3d>& m, const char*) {
    if (at().has(key)) m = 1e-3 * at().vector3(key, Eigen::Vector3d::Zero());
  }
  // [roll, pitch, yaw] in degrees (fixed axes).
  void rotation(const char* key, Eigen::Matrix3d& R, const char*) {
    R = hal::rpy_rotation(M_PI / 180.0 * at().vector3(key, kDeg * hal::rotation_rpy(R)));
  }
  // A list of {xyz_mm, rpy_deg}.
  void poses(const char* key, std::vector<Eigen::Isometry3d>& out, const char*) {
    for (auto w : at().sections(key)) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = 1e-3 * w.vector3("xyz_mm", Eigen::Vector3d::Zero());
      T.linear() = hal::rpy_rotation(M_PI / 180.0 * w.vector3("rpy_deg", Eigen::Vector3d::Zero()));
      w.finish();
      out.push_back(T);
    }
  }
  void require(bool ok, const char* key, const std::string& message) {
    if (!ok) at().error(key, message);
  }
  void finish() { stack_.front().finish(); }

 private:
  hal::ConfigSection& at() { return stack_.back(); }
  std::vector<hal::ConfigSection> stack_;
};

// Lists each parameter with its value in the file's units.
class Lister {
 public:
  std::vector<ParamEntry> entries;
  void section(const char* name) { prefix_.push_back(prefix() + name + "."); }
  void end() { prefix_.pop_back(); }
  bool given(const char*) const { return false; }
  void length(const char* key, double& si, double lo, double hi, const char* unit,
              const char* meaning) {
    add(key, ParamEntry::Type::Number, unit, lo, hi, meaning).number = 1e3 * si;
  }
  void length_or_auto(const char* key, double& si, double lo, double hi, const char* meaning) {
    ParamEntry& e = add(key, ParamEntry::Type::Number, "mm", lo, hi, meaning);
    e.automatic = si < 0.0;
    e.number = e.automatic ? 0.0 : 1e3 * si;
  }
  void angle(const char* key, double& rad, double lo, double hi, const char* meaning) {
    add(key, ParamEntry::Type::Number, "deg", lo, hi, meaning).number = kDeg * rad;
  }
  void number(const char* key, double& x, double lo, double hi, const char* unit,
              const char* meaning) {
    add(key, ParamEntry::Type::Number, unit, lo, hi, meaning).number = x;
  }
  void integer(const char* key, int& x, int lo, int hi, const char* meaning) {
    add(key, ParamEntry::Type::Integer, "", lo, hi, meaning).number = x;
  }
  void boolean(const char* key, bool& x, const char* meaning) {
    add(key, ParamEntry::Type::Boolean, "", 0, 1, meaning).flag = x;
  }
  void choice(const char* key, std::string& x, const std::vector<std::string>& allowed,
              const char* meaning) {
    ParamEntry& e = add(key, ParamEntry::Type::Choice, "", 0, 0, meaning);
    e.text = x;
    e.choices = allowed;
  }
  void text(const char* key, std::string& x, const char* meaning) {
    add(key, ParamEntry::Type::Text, "", 0, 0, meaning).text = x;
  }
  void file(const char* key, std::string& path, const char* meaning) {
    add(key, ParamEntry::Type::File, "", 0, 0, meaning).text = path;
  }
  void position(const char* key, Eigen::Vector3d& m, const char* meaning) {
    ParamEntry& e = add(key, ParamEntry::Type::Vector, "mm", 0, 0, meaning);
    e.values = {1e3 * m.x(), 1e3 * m.y(), 1e3 * m.z()};
  }
  void optional_position(const char* key, std::optional<Eigen::Vector3d>& m, const char* meaning) {
    ParamEntry& e = add(key, ParamEntry::Type::Vector, "mm", 0, 0, meaning);
    e.automatic = !m;
    if (m) e.values = {1e3 * m->x(), 1e3 * m->y(), 1e3 * m->z()};
  }
  void rotation(const char* key, Eigen::Matrix3d& R, const char* meaning) {
    ParamEntry& e = add(key, ParamEntry::Type::Vector, "deg", 0, 0, meaning);
    const Eigen::Vector3d rpy = kDeg * hal::rotation_rpy(R);
    e.values = {rpy.x() + 0.0, rpy.y() + 0.0, rpy.z() + 0.0};  // + 0.0: no "-0"
  }
  void poses(const char* key, std::vector<Eigen::Isometry3d>& out, const char* meaning) {
    add(key, ParamEntry::Type::Poses, "", 0, 0, meaning).number = static_cast<double>(out.size());
  }
  void require(bool, const char*, const std::string&) {}

 private:
  std::string prefix() const { return prefix_.empty() ? std::string() : prefix_.back(); }
  ParamEntry& add(const char* key, ParamEntry::Type type, const char* unit, double lo, double hi,
                  const char* meaning) {
    ParamEntry e;
    e.key = prefix() + key;
    e.type = type;
    e.unit = unit;
    e.min = lo;
    e.max = hi;
    e.meaning = meaning;
    entries.push_back(std::move(e));
    return entries.back();
  }
  std::vector<std::string> prefix_;
};

// Every parameter `visit(values, walker)` walks, with its value in `values` (a copy: the walk
// writes back what it read, which for a lister is what was there).
template <class T, class Visit>
std::vector<ParamEntry> listed(T values, Visit visit) {
  Lister lister;
  visit(values, lister);
  return std::move(lister.entries);
}

// `values` read from `section` by the same walk; finish() reports the keys no walk read.
template <class T, class Visit>
void load(T& values, hal::ConfigSection section, Visit visit) {
  Loader loader(std::move(section));
  visit(values, loader);
  loader.finish();
}

}  // namespace tracetwin::core::detail
