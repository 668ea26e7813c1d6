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
    case ParamEntry::Type::Text:
      return e.text;
    case ParamEntry::Type::File:
      return e.text.empty() ? json("none") : json(e.text);
    case ParamEntry::Type::Integer:
      return static_cast<long long>(std::llround(e.number));
    case ParamEntry::Type::Poses:
      return e.number == 0 ? json("none") : json(short_number(e.number) + " poses");
    case ParamEntry::Type::Vector: {
      if (e.automatic) return "calibrated in the run";
      json a = json::array();
      for (double x : e.values) a.push_back(figure(x));
      return a;
    }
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
    case ParamEntry::Type::Text:
      return "a name";
    case ParamEntry::Type::File:
      return "a file, relative to the scenario";
    case ParamEntry::Type::Vector:
      return std::string(e.unit == "deg" ? "roll, pitch, yaw" : "x, y, z") + " in " + e.unit;
    case ParamEntry::Type::Poses:
      return "a list of {xyz_mm, rpy_deg}";
    default:
      return short_number(e.min) + " .. " + short_number(e.max) +
             (e.unit.empty() ? "" : " " + e.unit) + (e.automatic ? ", or auto" : "");
  }
}
// A value's unit where it is written after the value (not for a vector, whose range says it).
std::string unit_after(const ParamEntry& e) {
  if (e.unit.empty() || e.automatic || e.type == ParamEntry::Type::Vector) return "";
  return " " + e.unit;
}
// Every key `tracetwin params` lists, with its section's prefix: pipeline.*, then calibration.*.
std::vector<std::pair<std::string, ParamEntry>> all_entries(const core::PipelineParams& p,
                                                            const core::PipelineSetup& s) {
  std::vector<std::pair<std::string, ParamEntry>> out;
  for (auto& e : core::pipeline_param_entries(p)) out.emplace_back("pipeline." + e.key, e);
  for (auto& e : core::calibration_param_entries(s)) out.emplace_back("calibration." + e.key, e);
  return out;
}
// `section.key.sub` into nested objects.
void put(json& out, const std::string& key, json value) {
  json* at = &out;
  std::size_t from = 0;
  for (std::size_t dot; (dot = key.find('.', from)) != std::string::npos; from = dot + 1)
    at = &(*at)[key.substr(from, dot - from)];
  (*at)[key.substr(from)] = std::move(value);
}
}  // namespace

nlohmann::ordered_json parameters_json(const core::PipelineParams& p, const core::PipelineSetup& s) {
  json out = json::object();
  for (const auto& [key, e] : all_entries(p, s)) {
    const auto dot = key.find('.');
    put(out[key.substr(0, dot)], key.substr(dot + 1), value_of(e));
  }
  return out;
}

std::string params_text(const core::PipelineParams& p, const core::PipelineSetup& s) {
  std::ostringstream o;
  for (const auto& [key, e] : all_entries(p, s)) {
    o << key << " = " << value_text(e) << unit_after(e) << "   [" << range_text(e) << "]\n    "
      << e.meaning << "\n";
  }
  return o.str();
}

std::string params_json_text(const core::PipelineParams& p, const core::PipelineSetup& s) {
  json a = json::array();
  for (const auto& [key, e] : all_entries(p, s)) {
    json j{{"key", key}, {"default", value_of(e)}, {"unit", e.unit}, {"meaning", e.meaning}};
    if (e.type == ParamEntry::Type::Choice)
      j["choices"] = e.choices;
    else if (e.type == ParamEntry::Type::Number || e.type == ParamEntry::Type::Integer)
      j["range"] = json::array({e.min, e.max});
    a.push_back(j);
  }
  return a.dump(2) + "\n";
}

std::string params_markdown(const core::PipelineParams& p, const core::PipelineSetup& s) {
  std::ostringstream o;
  o << "# Pipeline parameters\n\n"
       "Every key a scenario's `pipeline:` and `calibration:` sections (or `--set KEY=VALUE`) "
       "take, with its default, range and meaning. Written by `tracetwin params --markdown`; a "
       "test fails when this page and the code differ.\n\n"
       "| key | default | range | meaning |\n|---|---|---|---|\n";
  auto cell = [](const std::string& s) {  // a table cell: its own bars escaped
    std::string out;
    for (char c : s) {
      if (c == '|') out += '\\';
      out += c;
    }
    return out;
  };
  for (const auto& [key, e] : all_entries(p, s)) {
    o << "| `" << key << "` | " << cell(value_text(e)) << unit_after(e) << " | "
      << cell(range_text(e)) << " | " << cell(e.meaning) << " |\n";
  }
  return o.str();
}

std::string params_html_table(const core::PipelineParams& p, const core::PipelineSetup& s) {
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
  const auto defaults = all_entries({}, {});
  const auto used = all_entries(p, s);
  std::ostringstream o;
  o << "<table class=\"params\"><tr><th>key</th><th>value</th><th>meaning</th></tr>";
  for (std::size_t i = 0; i < used.size(); ++i) {
    const auto& [key, e] = used[i];
    const bool changed = i < defaults.size() && value_of(e) != value_of(defaults[i].second);
    o << "<tr" << (changed ? " class=\"set\"" : "") << "><td><code>" << escape(key)
      << "</code></td><td>" << escape(value_text(e)) << escape(unit_after(e));
    if (changed) o << " (default " << escape(value_text(defaults[i].second)) << ')';
    o << "</td><td>" << escape(e.meaning) << "</td></tr>";
  }
  o << "</table>";
  return o.str();
}

}  // namespace tracetwin::tools
