#include "tracetwin/core/cell_calibration.hpp"

#include <sstream>

#include "pose_yaml.hpp"
#include "tracetwin/hal/config.hpp"

namespace tracetwin::core {

namespace {
// Each line of `text` indented by two spaces: a file's contents as a section.
std::string indented(const std::string& text) {
  std::istringstream in(text);
  std::ostringstream out;
  for (std::string line; std::getline(in, line);) out << "  " << line << "\n";
  return out.str();
}
std::string mm3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s.precision(12);
  s << "[" << v.x() * 1e3 << ", " << v.y() * 1e3 << ", " << v.z() * 1e3 << "]";
  return s.str();
}
}  // namespace

std::string cell_calibration_yaml(const PipelineResult& r, const PipelineSetup& s) {
  std::ostringstream o;
  o.precision(12);
  o << "# Cell calibration (tracetwin calibrate all): read back with calibration.file\n";
  o << "robot:\n" << indented(robot_calibration_yaml(r.robot_calibration));
  o << "tool:\n  body: " << s.tool_body
    << "\n  body_tcp_xyz_mm: " << mm3(r.T_toolbody_tcp.translation()) << "\n";
  if (r.tool_calibration) o << "  rms_mm: " << r.tool_calibration->rms_residual_m * 1e3 << "\n";
  o << "scanner:\n" << indented(scanner_calibration_yaml(r.scanner));
  if (r.scanner_calibration) o << "  rms_mm: " << r.scanner_calibration->rms_m * 1e3 << "\n";
  o << "pen:\n  body: " << s.pen_body << "\n  tip_mm: " << mm3(r.pen_tip_offset) << "\n";
  if (r.pen_calibration) o << "  rms_mm: " << r.pen_calibration->rms_residual_m * 1e3 << "\n";
  return o.str();
}

void read_cell_calibration(const std::string& file, PipelineSetup& s) {
  auto d = std::make_shared<hal::ConfigDiagnostics>();
  hal::ConfigSection root = hal::ConfigSection::load_file(file, d);
  if (root.has("robot")) s.robot_calibration = read_robot_calibration(root.section("robot"));
  if (root.has("tool")) {
    auto t = root.section("tool");
    s.tool_body = t.text("body", s.tool_body);
    s.T_toolbody_tcp.translation() = 1e-3 * t.vector3("body_tcp_xyz_mm", Eigen::Vector3d::Zero());
    s.tool_tcp_given = true;
    t.number("rms_mm", 0.0, 0.0, 1e6);
    t.finish();
  }
  if (root.has("scanner")) {
    auto c = root.section("scanner");
    c.number("rms_mm", 0.0, 0.0, 1e6);
    s.scanner = read_scanner_calibration(c);
    s.scanner_from_file = true;
  }
  if (root.has("pen")) {
    auto p = root.section("pen");
    s.pen_body = p.text("body", s.pen_body);
    s.pen_tip_offset = 1e-3 * p.vector3("tip_mm", Eigen::Vector3d::Zero());
    p.number("rms_mm", 0.0, 0.0, 1e6);
    p.finish();
  }
  root.finish();
  d->throw_if_any();
}

}  // namespace tracetwin::core
