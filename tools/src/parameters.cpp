#include "parameters.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "json_text.hpp"

namespace tracetwin::tools {

namespace {
using core::ParamEntry;
using json = nlohmann::ordered_json;

json value_of(const ParamEntry& e) {
  switch (e.type) {
    case ParamEntry::Type::Boolean:
      return e.flag;
    case ParamEntry::Type::Choice:
      return e.text;
    case ParamEntry::Type::Integer:
      return static_cast<long long>(std::llround(e.number));
    case ParamEntry::Type::Number:
      break;
  }
  if (e.automatic) return "auto";
  return figure(e.number);
}
std::string value_text(const ParamEntry& e) {
  const json v = value_of(e);
  return v.is_string() ? v.get<std::string>() : v.dump();
}
std::string range_text(const ParamEntry& e) {
  switch (e.type) {
    case ParamEntry::Type::Boolean:
      return "true | false";
    case ParamEntry::Type::Choice: {
      std::string s;
      for (const auto& c : e.choices) s += (s.empty() ? "" : " | ") + c;
      return s;
    }
    default:
      return short_number(e.min) + " .. " + short_number(e.max) +
             (e.unit.empty() ? "" : " " + e.unit) + (e.automatic ? ", or auto" : "");
  }
}
json mm3(const Eigen::Vector3d& v) {
  return json::array({figure(v.x() * 1e3), figure(v.y() * 1e3), figure(v.z() * 1e3)});
}
}  // namespace

nlohmann::ordered_json parameters_json(const core::PipelineParams& p, const core::PipelineSetup& s) {
  json out = json::object();
  for (const ParamEntry& e : core::pipeline_param_entries(p)) {
    const auto dot = e.key.find('.');
    if (dot == std::string::npos)
      out[e.key] = value_of(e);
    else
      out[e.key.substr(0, dot)][e.key.substr(dot + 1)] = value_of(e);
  }
  json c;
  c["pen_tip_mm"] = s.pen_tip_offset ? mm3(*s.pen_tip_offset) : json("calibrated in the run");
  c["tool_body_tcp_mm"] = mm3(s.T_toolbody_tcp.translation());
  c["flange_tcp_mm"] = mm3(s.T_flange_tcp.translation());
  c["robot"] = s.robot_calibration ? "file" : "calibrated in the run";
  c["scanner_body_scanner_mm"] = mm3(s.scanner.T_body_scanner.translation());
  c["task"] = s.contact_task ? "contact" : "non_contact";
  c["test_offset_mm"] = figure(s.test_offset_m * 1e3);
  c["correction_window_mm"] = figure(s.correction_window_m * 1e3);
  c["correction_max_turn_deg"] = figure(s.correction_max_turn_rad * 180.0 / M_PI);
  c["correction_min_window_mm"] = figure(s.correction_min_window_m * 1e3);
  c["surface_fusion"] = s.surface_fusion;
  out["calibration"] = c;
  return out;
}

std::string params_text(const core::PipelineParams& p) {
  std::ostringstream o;
  for (const ParamEntry& e : core::pipeline_param_entries(p)) {
    o << "pipeline." << e.key << " = " << value_text(e) << (e.unit.empty() ? "" : " " + e.unit)
      << "   [" << range_text(e) << "]\n    " << e.meaning << "\n";
  }
  return o.str();
}

std::string params_json_text(const core::PipelineParams& p) {
  json a = json::array();
  for (const ParamEntry& e : core::pipeline_param_entries(p)) {
    json j{{"key", "pipeline." + e.key}, {"default", value_of(e)}, {"unit", e.unit},
           {"meaning", e.meaning}};
    if (e.type == ParamEntry::Type::Choice)
      j["choices"] = e.choices;
    else if (e.type != ParamEntry::Type::Boolean)
      j["range"] = json::array({e.min, e.max});
    a.push_back(j);
  }
  return a.dump(2) + "\n";
}

std::string params_markdown(const core::PipelineParams& p) {
  std::ostringstream o;
  o << "# Pipeline parameters\n\n"
       "Every key a scenario's `pipeline:` section (or `--set pipeline.KEY=VALUE`) takes, with "
       "its default, range and meaning. Written by `tracetwin params --markdown`; a test fails "
       "when this page and the code differ.\n\n"
       "| key | default | range | meaning |\n|---|---|---|---|\n";
  auto cell = [](const std::string& s) {  // a table cell: its own bars escaped
    std::string out;
    for (char c : s) {
      if (c == '|') out += '\\';
      out += c;
    }
    return out;
  };
  for (const ParamEntry& e : core::pipeline_param_entries(p)) {
    o << "| `pipeline." << e.key << "` | " << value_text(e)
      << (e.unit.empty() || e.automatic ? "" : " " + e.unit) << " | " << cell(range_text(e))
      << " | " << cell(e.meaning) << " |\n";
  }
  return o.str();
}

std::string params_html_table(const core::PipelineParams& p) {
  auto escape = [](const std::string& t) {
    std::string o;
    for (char c : t) {
      if (c == '<') o += "&lt;";
      else if (c == '>') o += "&gt;";
      else if (c == '&') o += "&amp;";
      else o += c;
    }
    return o;
  };
  const auto defaults = core::pipeline_param_entries();
  const auto used = core::pipeline_param_entries(p);
  std::ostringstream o;
  o << "<table class=\"params\"><tr><th>key</th><th>value</th><th>meaning</th></tr>";
  for (std::size_t i = 0; i < used.size(); ++i) {
    const ParamEntry& e = used[i];
    const bool changed = i < defaults.size() && value_of(e) != value_of(defaults[i]);
    o << "<tr" << (changed ? " class=\"set\"" : "") << "><td><code>pipeline." << escape(e.key)
      << "</code></td><td>" << escape(value_text(e));
    if (!e.unit.empty() && !e.automatic) o << ' ' << escape(e.unit);
    if (changed) o << " (default " << escape(value_text(defaults[i])) << ')';
    o << "</td><td>" << escape(e.meaning) << "</td></tr>";
  }
  o << "</table>";
  return o.str();
}

}  // namespace tracetwin::tools
