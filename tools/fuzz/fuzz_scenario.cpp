// Fuzz target for the scenario loader: any text must load or throw hal::ConfigError (a
// problem with its file, line and field), never crash, hang, read out of bounds or throw
// anything else. Each input goes through the YAML parse, the duplicate-key check, the
// scenario's top level and the pipeline's parameters, and every key of every section is read
// as each type. Seeds: the YAML files in the folders given (the project's scenarios and test
// data); besides the generic edits, a whole line is repeated (duplicate keys, sections).
//   fuzz_scenario [--iterations N] [--seed S] DIR...
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_driver.hpp"
#include "tracetwin/core/params.hpp"
#include "tracetwin/hal/scenario.hpp"

using namespace tracetwin;

namespace {
std::uint64_t g_loaded = 0, g_refused = 0;
std::mt19937_64 g_lines(7);

// Reads every key of a section as every kind of value, and its subsections (bounded depth).
void read_everything(hal::ConfigSection s, int depth) {
  if (depth > 8) return;
  for (const auto& k : s.keys()) {
    s.number(k, 0.0);
    s.text(k, "");
    s.boolean(k, false);
    s.vector3(k, Eigen::Vector3d::Zero());
    if (s.has(k)) {
      read_everything(s.section(k), depth + 1);
      for (auto sub : s.sections(k)) read_everything(sub, depth + 1);
    }
  }
  s.finish();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    hal::Scenario s = hal::parse_scenario(text, "fuzz/scenario.yaml");
    core::load_pipeline_params(s.pipeline);
    s.root.diagnostics()->throw_if_any();
    ++g_loaded;
    // Then every key read as every type: type errors are expected, crashes are not.
    read_everything(s.root, 0);
    s.root.diagnostics()->throw_if_any();
  } catch (const hal::ConfigError&) {
    ++g_refused;
  }
  return 0;
}

#ifndef TRACETWIN_LIBFUZZER
int main(int argc, char** argv) {
  const auto o = tracetwin::fuzz::parse_options(argc, argv, "fuzz_scenario");
  std::vector<tracetwin::fuzz::Bytes> corpus;
  for (const auto& dir : o.paths)
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.path().extension() == ".yaml") {
        std::ifstream in(e.path(), std::ios::binary);
        std::ostringstream b;
        b << in.rdbuf();
        // Comments dropped: the same structure in fewer bytes, so more inputs per second.
        std::string t;
        std::istringstream lines(b.str());
        for (std::string l; std::getline(lines, l);) {
          const auto hash = l.find(" #");
          if (!l.empty() && l[0] == '#') continue;
          t += (hash == std::string::npos ? l : l.substr(0, hash)) + "\n";
        }
        corpus.emplace_back(t.begin(), t.end());
        // And each top-level section on its own: the structure in short inputs (yaml-cpp
        // parses a few MB/s, so the input's length sets the rate).
        std::string part;
        auto flush = [&] {
          if (!part.empty()) corpus.emplace_back(part.begin(), part.end());
          part.clear();
        };
        std::istringstream again(t);
        for (std::string l; std::getline(again, l);) {
          if (!l.empty() && l[0] != ' ' && l[0] != '-') flush();
          part += l + "\n";
        }
        flush();
      }
  return tracetwin::fuzz::run(
      "fuzz_scenario", o, corpus,
      [](tracetwin::fuzz::Bytes& b) {  // one line repeated after itself
        std::vector<std::size_t> starts{0};
        for (std::size_t i = 0; i + 1 < b.size(); ++i)
          if (b[i] == '\n') starts.push_back(i + 1);
        const std::size_t a = starts[g_lines() % starts.size()];
        std::size_t e = a;
        while (e < b.size() && b[e] != '\n') ++e;
        if (e < b.size()) ++e;
        b.insert(b.begin() + static_cast<long>(e), b.begin() + static_cast<long>(a),
                 b.begin() + static_cast<long>(e));
      },
      [] {
        return std::to_string(g_loaded) + " loaded, " + std::to_string(g_refused) +
               " with problems";
      });
}
#endif
