#include "generate.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "splitmix.hpp"
#include "tracetwin/hal/config.hpp"
#include "wiring.hpp"

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {

constexpr double kDeg = M_PI / 180.0;

// A platform pose as the scenario writes it (xyz_mm, fixed-axis rpy_deg) and back.
Eigen::Isometry3d pose_of(const YAML::Node& n, const std::string& where) {
  const auto v3 = [&](const char* key, bool required) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    if (!n[key]) {
      if (required) throw std::invalid_argument(where + "." + key + ": is required");
      return v;
    }
    if (!n[key].IsSequence() || n[key].size() != 3)
      throw std::invalid_argument(where + "." + key + ": expected [x, y, z]");
    for (int i = 0; i < 3; ++i) v[i] = n[key][i].as<double>();
    return v;
  };
  const Eigen::Vector3d xyz = v3("xyz_mm", true), rpy = v3("rpy_deg", false) * kDeg;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = xyz;
  T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

// To a thousandth (of a mm or a degree): far below what a placement means.
std::string number(double v) {
  std::ostringstream s;
  s << std::round(v * 1e3) / 1e3 + 0.0;
  return s.str();
}

YAML::Node pose_node(const Eigen::Isometry3d& T) {
  // Fixed-axis roll, pitch, yaw (R = Rz·Ry·Rx), pitch within ±90°.
  const Eigen::Matrix3d& R = T.linear();
  const Eigen::Vector3d rpy(std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)),
                            std::atan2(R(1, 0), R(0, 0)));
  YAML::Node n, xyz, rpy_deg;
  for (int i = 0; i < 3; ++i) xyz.push_back(number(T.translation()[i]));
  for (int i = 0; i < 3; ++i) rpy_deg.push_back(number(rpy[i] / kDeg));
  auto& rpy_node = rpy_deg;
  xyz.SetStyle(YAML::EmitterStyle::Flow);
  rpy_node.SetStyle(YAML::EmitterStyle::Flow);
  n["xyz_mm"] = xyz;
  n["rpy_deg"] = rpy_node;
  return n;
}

// A path the scenario gives relative to its own folder, made relative to the family's folder.
std::string moved_path(const std::string& value, const fs::path& base_dir, const fs::path& out) {
  const fs::path p = fs::path(value).is_absolute() ? fs::path(value) : base_dir / value;
  return fs::relative(fs::weakly_canonical(p), fs::weakly_canonical(out)).generic_string();
}

void move_path_key(YAML::Node section, const char* key, const fs::path& base_dir,
                   const fs::path& out) {
  if (section && section.IsMap() && section[key] && section[key].IsScalar())
    section[key] = moved_path(section[key].as<std::string>(), base_dir, out);
}

// The workpiece MJCF with its `wp_body` geom scaled by `scale` (x, y, z shares; a cylinder's
// radius by x, and `scale`'s y set to it): the geom's size and its position, so that it still
// stands on its frame's origin (the platform).
std::string resized_workpiece(const std::string& file, std::array<double, 3>& scale) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("generate: cannot read the workpiece " + file);
  std::stringstream buf;
  buf << in.rdbuf();
  std::string xml = buf.str();
  const std::regex geom(R"re(<geom\b[^>]*\bname="wp_body"[^>]*>)re");
  std::smatch m;
  if (!std::regex_search(xml, m, geom))
    throw std::invalid_argument("generate: --size-pct: " + file + " has no geom named wp_body");
  std::string g = m.str();
  std::smatch t;
  const std::string type =
      std::regex_search(g, t, std::regex(R"re(\btype="([a-z]+)")re")) ? t[1].str() : "sphere";
  if (type != "box" && type != "cylinder")
    throw std::invalid_argument("generate: --size-pct: the workpiece " + file + " is a " + type +
                                ": only a box or a cylinder has sizes to scale");
  if (type == "cylinder") scale[1] = scale[0];  // its diameter, both across the table
  const std::array<double, 3> s = type == "box" ? scale : std::array<double, 3>{scale[0], scale[2], 1.0};
  auto rescale = [&](const std::string& attr, const std::array<double, 3>& k) {
    std::smatch a;
    if (!std::regex_search(g, a, std::regex("\\b" + attr + R"re(="([^"]*)")re"))) return;
    std::istringstream vs(a[1].str());
    std::ostringstream out;
    out << std::setprecision(9);
    double v = 0.0;
    for (int i = 0; vs >> v; ++i) out << (i ? " " : "") << v * k[std::min(i, 2)];
    g = g.substr(0, a.position(1)) + out.str() + g.substr(a.position(1) + a.length(1));
  };
  rescale("size", s);
  rescale("pos", scale);  // the position is in the body frame: x, y, z
  xml.replace(m.position(0), m.length(0), g);
  std::ostringstream head;
  head << "<!-- Generated by tracetwin generate: " << fs::path(file).filename().string()
       << " scaled to " << number(100 * scale[0]) << " / " << number(100 * scale[1]) << " / "
       << number(100 * scale[2]) << " % (x / y / z). -->\n";
  return head.str() + xml;
}

}  // namespace

std::vector<GeneratedScenario> generate_family(const FamilySpec& spec,
                                               const hal::DeviceRegistry& registry) {
  if (spec.count < 1 || spec.count > 100000)
    throw std::invalid_argument("generate: --count " + std::to_string(spec.count) +
                                " is outside [1, 100000]");
  for (const auto& [name, r] : {std::pair{"--dx-mm", spec.dx_mm}, std::pair{"--dy-mm", spec.dy_mm},
                                std::pair{"--yaw-deg", spec.yaw_deg}})
    if (!(r[0] <= r[1]))
      throw std::invalid_argument(std::string("generate: ") + name + ": expected LOW,HIGH with LOW <= HIGH");
  if (spec.size_pct && !((*spec.size_pct)[0] <= (*spec.size_pct)[1] && (*spec.size_pct)[0] > 0))
    throw std::invalid_argument("generate: --size-pct: expected LOW,HIGH with 0 < LOW <= HIGH");
  if (spec.out_dir.empty()) throw std::invalid_argument("generate: --out DIR is required");
  // The base must itself be a valid scenario: its own errors are reported against its file.
  const LoadedScenario base = load_and_validate(spec.base, {}, registry);
  if (!base.twin)
    throw std::invalid_argument("generate: " + spec.base +
                                " is not a twin scenario: a family places the twin's work object");
  const fs::path base_dir = fs::absolute(spec.base).parent_path();
  YAML::Node root = YAML::LoadFile(spec.base);
  YAML::Node cell = root["cell"];
  if (!cell || !cell.IsMap() || !cell["work_pose"])
    throw std::invalid_argument("generate: " + spec.base +
                                ": cell.work_pose is required (the placement the family varies)");
  const Eigen::Isometry3d work = pose_of(cell["work_pose"], "cell.work_pose");
  std::optional<Eigen::Isometry3d> moved;
  if (cell["work_pose_after_programming"])
    moved = pose_of(cell["work_pose_after_programming"], "cell.work_pose_after_programming");
  const std::string name = base.scenario.name;
  const fs::path out = spec.out_dir;
  fs::create_directories(out);
  // Paths are written relative to the family's folder; the cell's files always (their
  // defaults are relative to the base's folder).
  cell["model"] = moved_path(base.cell.model, fs::current_path(), out);
  cell["workpiece"] = moved_path(base.cell.workpiece, fs::current_path(), out);
  if (YAML::Node cal = root["calibration"]) {
    move_path_key(cal, "file", base_dir, out);
    move_path_key(cal["robot"], "file", base_dir, out);
    move_path_key(cal["scanner"], "file", base_dir, out);
  }
  if (YAML::Node inc = root["include"]; inc && inc.IsSequence())
    for (std::size_t i = 0; i < inc.size(); ++i)
      inc[i] = moved_path(inc[i].as<std::string>(), base_dir, out);

  std::uint64_t state = spec.seed;
  const int digits = static_cast<int>(std::to_string(spec.count).size());
  std::vector<GeneratedScenario> family;
  for (int k = 1; k <= spec.count; ++k) {
    // Drawn to a tenth of a millimetre or degree, so the file says exactly what was drawn.
    const auto draw = [&](const std::array<double, 2>& r) {
      return std::round(10.0 * uniform(state, r[0], r[1])) / 10.0;
    };
    const double dx = draw(spec.dx_mm), dy = draw(spec.dy_mm), dyaw = draw(spec.yaw_deg);
    // The platform turned about its own origin's vertical and moved across the table; a move
    // after programming keeps its place relative to the platform.
    Eigen::Isometry3d placed = work;
    placed.linear() = Eigen::AngleAxisd(dyaw * kDeg, Eigen::Vector3d::UnitZ()) * work.linear();
    placed.translation() += Eigen::Vector3d(dx, dy, 0.0);
    std::ostringstream nm;
    nm << name << "_p" << std::setw(digits) << std::setfill('0') << k;
    std::array<double, 3> scale{1.0, 1.0, 1.0};
    if (spec.size_pct)
      for (double& k : scale) k = draw(*spec.size_pct) / 100.0;
    YAML::Node doc = YAML::Clone(root);
    doc["name"] = nm.str();
    if (spec.size_pct) {
      const fs::path wp = out / (nm.str() + "_workpiece.xml");
      std::ofstream o(wp);
      o << resized_workpiece(base.cell.workpiece, scale);
      if (!o) throw std::runtime_error("generate: cannot write " + wp.string());
      doc["cell"]["workpiece"] = wp.filename().string();
    }
    doc["seed"] = base.scenario.seed + static_cast<std::uint64_t>(k);
    std::ostringstream d;
    d << base.scenario.description << " (placed " << number(dx) << ", " << number(dy)
      << " mm and " << number(dyaw) << "° from " << fs::path(spec.base).filename().string();
    if (spec.size_pct)
      d << ", the workpiece scaled to " << number(100 * scale[0]) << " / " << number(100 * scale[1])
        << " / " << number(100 * scale[2]) << " %";
    d << ")";
    doc["description"] = d.str();
    doc["cell"]["work_pose"] = pose_node(placed);
    if (moved) doc["cell"]["work_pose_after_programming"] = pose_node(placed * work.inverse() * *moved);
    const fs::path file = out / (nm.str() + ".yaml");
    {
      std::ofstream o(file);
      if (!o) throw std::runtime_error("generate: cannot write " + file.string());
      YAML::Emitter e;
      e << doc;
      o << "# Generated by `tracetwin generate " << spec.base << "` (draw " << k << " of "
        << spec.count << ", seed " << spec.seed << ").\n"
        << e.c_str() << '\n';
      if (!o) throw std::runtime_error("generate: cannot write " + file.string());
    }
    // Read back as any run would: a file the family wrote must load, with the pose drawn.
    const LoadedScenario check = load_and_validate(file.string(), {}, registry);
    if ((check.cell.T_world_work.translation() - 1e-3 * placed.translation()).norm() > 1e-9)
      throw std::invalid_argument("generate: " + spec.base +
                                  ": an include: sets cell.work_pose over the placement drawn");
    family.push_back({file.string(), nm.str(), placed.translation().x(), placed.translation().y(),
                      std::atan2(placed.linear()(1, 0), placed.linear()(0, 0)) / kDeg,
                      {100 * scale[0], 100 * scale[1], 100 * scale[2]}});
  }
  return family;
}

}  // namespace tracetwin::tools
