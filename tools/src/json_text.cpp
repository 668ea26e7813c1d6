#include "json_text.hpp"

#include <cmath>
#include <cstdio>

namespace tracetwin::tools {

namespace {
using json = nlohmann::ordered_json;

void write(const json& j, int depth, int line_depth, std::string& out) {
  if (j.is_number_float()) {  // six significant digits, the figures' precision
    const double v = j.get<double>();
    if (!std::isfinite(v)) {
      out.append("null");
      return;
    }
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    out.append(b);
    return;
  }
  const bool container = j.is_object() || j.is_array();
  if (!container || j.empty()) {
    out.append(j.dump(-1, ' ', false, json::error_handler_t::replace));
    return;
  }
  const bool lines = depth < line_depth;
  out.push_back(j.is_object() ? '{' : '[');
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) out.push_back(',');
    if (lines) {
      out.push_back('\n');
      out.append(static_cast<std::size_t>(2 * (depth + 1)), ' ');
    } else if (!first) {
      out.push_back(' ');
    }
    first = false;
    if (j.is_object()) {
      out.append(json(it.key()).dump(-1, ' ', false, json::error_handler_t::replace));
      out.append(": ");
    }
    write(it.value(), depth + 1, line_depth, out);
  }
  if (lines) {
    out.push_back('\n');
    out.append(static_cast<std::size_t>(2 * depth), ' ');
  }
  out.push_back(j.is_object() ? '}' : ']');
}
}  // namespace

json figure(double v) {
  if (!std::isfinite(v)) return nullptr;
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return std::stod(b);
}

std::string json_text(const json& j, int line_depth) {
  std::string out;
  write(j, 0, line_depth, out);
  return out + "\n";
}

std::string short_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace tracetwin::tools
