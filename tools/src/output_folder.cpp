#include "output_folder.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {
constexpr const char* kManifest = ".tracetwin-outputs";

bool is_report_or_program(const std::string& n) {
  auto ends = [&](const char* s) {
    const std::string e(s);
    return n.size() >= e.size() && n.compare(n.size() - e.size(), e.size(), e) == 0;
  };
  if (n == "report.json" || n == "report.html") return true;
  return n.rfind("TT_", 0) == 0 && (ends(".JBI") || ends(".csv"));
}
bool plain_name(const std::string& n) {
  return !n.empty() && n != "." && n != ".." && n.find('/') == std::string::npos;
}
void remove_file(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
  if (ec && fs::exists(p))
    throw std::runtime_error("outputs: cannot remove the earlier run's " + p.string() + ": " +
                             ec.message());
}
}  // namespace

void remove_previous_outputs(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  const fs::path manifest = fs::path(dir) / kManifest;
  if (std::ifstream in(manifest); in)
    for (std::string n; std::getline(in, n);)
      if (plain_name(n)) remove_file(fs::path(dir) / n);
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && is_report_or_program(e.path().filename().string()))
      remove_file(e.path());
  remove_file(manifest);
}

OutputFolder::OutputFolder(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_))
    throw std::runtime_error("outputs: cannot create the folder " + dir_ + ": " + ec.message());
  remove_previous_outputs(dir_);
  staging_ = (fs::path(dir_) / (".partial-" + std::to_string(::getpid()))).string();
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec))
    throw std::runtime_error("outputs: cannot create " + staging_ + ": " + ec.message());
}

OutputFolder::~OutputFolder() {
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

std::string file_bytes(const std::string& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + file);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string OutputFolder::file(const std::string& name) {
  if (!plain_name(name)) throw std::invalid_argument("outputs: '" + name + "' is not a file name");
  if (committed_) throw std::logic_error("outputs: " + dir_ + " is already committed");
  names_.insert(name);
  return (fs::path(staging_) / name).string();
}

void OutputFolder::discard() {
  std::error_code ec;
  for (const auto& n : names_) fs::remove(fs::path(staging_) / n, ec);
  names_.clear();
}

void OutputFolder::commit() {
  std::ofstream manifest(fs::path(dir_) / kManifest, std::ios::trunc);
  for (const auto& n : names_) {
    const fs::path from = fs::path(staging_) / n;
    if (!fs::exists(from)) continue;  // asked for, never written
    std::error_code ec;
    fs::rename(from, fs::path(dir_) / n, ec);
    if (ec)
      throw std::runtime_error("outputs: cannot move " + from.string() + " into " + dir_ + ": " +
                               ec.message());
    manifest << n << '\n';
  }
  if (!manifest) throw std::runtime_error("outputs: cannot write the manifest in " + dir_);
  committed_ = true;
}

}  // namespace tracetwin::tools
