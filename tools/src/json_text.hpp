// JSON as the CLI prints it and report.json is written: objects and arrays down to `line_depth`
// one entry per line, deeper ones on one line with ", " and ": " between their parts; numbers
// with six significant digits.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace tracetwin::tools {

/// A figure as every output gives it: six significant digits; not finite: null.
nlohmann::ordered_json figure(double v);
/// The same as text (for pages, messages and scripts): "%.6g", "null" when not finite.
std::string short_number(double v);

/// `j` as text; strings that are not UTF-8 (a device's name, an error message) are written
/// with U+FFFD for the bytes they cannot be, rather than failing.
std::string json_text(const nlohmann::ordered_json& j, int line_depth = 1);

}  // namespace tracetwin::tools
