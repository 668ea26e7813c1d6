#include "recording.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include <zlib.h>

namespace tracetwin::tools {

namespace fs = std::filesystem;

namespace {
constexpr int kFormat = 3;
constexpr char kTruthMagic[8] = {'T', 'T', 'T', 'R', 'U', 'T', 'H', '5'};

std::string read_all(const std::string& file, const char* what) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("replay: cannot read " + std::string(what) + " " + file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
std::uint32_t crc_of(const std::string& bytes) {
  return static_cast<std::uint32_t>(crc32(crc32(0L, Z_NULL, 0),
                                          reinterpret_cast<const Bytef*>(bytes.data()),
                                          static_cast<uInt>(bytes.size())));
}
}  // namespace

bool replay_can_set(const std::string& key) {
  for (const char* prefix : {"pipeline.", "calibration.", "expect."})
    if (key.rfind(prefix, 0) == 0) return true;
  return false;
}

std::string content_hash(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64 offset basis and prime
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

RecordedRun begin_recording(const std::string& dir, const std::string& scenario_file,
                            const std::vector<std::string>& overrides, bool twin) {
  fs::create_directories(dir);
  RecordedRun r;
  r.scenario = fs::absolute(scenario_file).string();
  const std::string text = read_all(r.scenario, "the scenario");
  r.scenario_hash = content_hash(text);
  r.overrides = overrides;
  r.twin = twin;
  // Unique per recording: the content with the moment and the process.
  std::random_device rd;
  std::ostringstream seed;
  seed << text << '\n'
       << std::chrono::system_clock::now().time_since_epoch().count() << ' ' << ::getpid()
       << ' ' << rd();
  r.id = content_hash(seed.str());
  std::ofstream y(fs::path(dir) / "scenario.yaml", std::ios::binary | std::ios::trunc);
  y << text;
  std::ofstream t(fs::path(dir) / "run.txt", std::ios::trunc);
  t << "format " << kFormat << "\nid " << r.id << "\nscenario " << r.scenario
    << "\nscenario_hash " << r.scenario_hash << "\n";
  for (const auto& o : overrides) t << "set " << o << "\n";
  t << "twin " << (twin ? 1 : 0) << "\n";
  if (!y || !t) throw std::runtime_error("record: cannot write run.txt and scenario.yaml in " + dir);
  return r;
}

RecordedRun read_recorded_run(const std::string& dir) {
  const std::string file = (fs::path(dir) / "run.txt").string();
  std::ifstream in(file);
  if (!in) throw std::runtime_error("replay: no recording in " + dir + " (" + file + " missing)");
  RecordedRun r;
  int format = 0, n = 0;
  bool twin_seen = false;
  for (std::string line; std::getline(in, line);) {
    ++n;
    const auto sp = line.find(' ');
    const std::string key = line.substr(0, sp), value = sp == std::string::npos ? "" : line.substr(sp + 1);
    if (key == "format" && (value == "3"))
      format = 3;
    else if (key == "format")
      throw std::runtime_error("replay: " + file + ":" + std::to_string(n) + ": format " + value +
                               " (this tracetwin replays format " + std::to_string(kFormat) +
                               "; record the run again)");
    else if (key == "id" && !value.empty())
      r.id = value;
    else if (key == "scenario" && !value.empty())
      r.scenario = value;
    else if (key == "scenario_hash" && value.size() == 16)
      r.scenario_hash = value;
    else if (key == "set")
      r.overrides.push_back(value);
    else if (key == "twin" && (value == "0" || value == "1"))
      r.twin = value == "1", twin_seen = true;
    else
      throw std::runtime_error("replay: " + file + ":" + std::to_string(n) + ": unexpected line '" +
                               line + "'");
  }
  if (format != kFormat)
    throw std::runtime_error("replay: " + file +
                             " has no 'format' line: an older recording (record the run again)");
  if (r.id.empty() || r.scenario.empty() || r.scenario_hash.empty() || !twin_seen)
    throw std::runtime_error("replay: " + file +
                             " lacks one of id, scenario, scenario_hash, twin");
  const std::string now = content_hash(read_all(r.scenario, "the recorded scenario"));
  if (now != r.scenario_hash)
    throw std::runtime_error("replay: the scenario " + r.scenario +
                             " has changed since it was recorded (content hash " + now +
                             ", recorded " + r.scenario_hash + "); the recorded text is in " +
                             (fs::path(dir) / "scenario.yaml").string());
  return r;
}

void write_truth(const std::string& file, const std::string& recording_id,
                 const RecordedTruth& truth, const TruthRecorder& rec) {
  std::string b(kTruthMagic, sizeof kTruthMagic);
  auto put_n = [&](std::uint64_t n) { b.append(reinterpret_cast<const char*>(&n), sizeof n); };
  auto put_text = [&](const std::string& s) {
    put_n(s.size());
    b.append(s);
  };
  auto put_points = [&](const core::Points& p) {
    put_n(p.size());
    for (const auto& v : p) b.append(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double));
  };
  put_text(recording_id);
  for (const auto* c : {&truth.curve, &truth.curve_now}) {
    put_points(c->points);
    put_points(c->normals);
  }
  put_points({truth.pen_tip.value_or(Eigen::Vector3d::Constant(std::nan(""))), truth.tool_tcp});
  const Eigen::Matrix3d R = truth.T_body_scanner.linear();
  put_points({truth.T_body_scanner.translation(), R.col(0), R.col(1), R.col(2)});
  put_points({Eigen::Vector3d(truth.depth_camera.focal_scale, truth.depth_camera.principal_px.x(),
                              truth.depth_camera.principal_px.y()),
              Eigen::Vector3d(truth.depth_camera.distortion_m, 0.0, 0.0)});
  put_n(rec.tcp().size());
  for (const auto& [name, pts] : rec.tcp()) {
    put_text(name);
    put_points(pts);
  }
  const std::uint32_t crc = crc_of(b);
  b.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  std::ofstream o(file, std::ios::binary | std::ios::trunc);
  if (!(o << b)) throw std::runtime_error("record: cannot write " + file);
}

RecordedTruth read_truth(const std::string& file, const std::string& recording_id,
                         TruthRecorder& rec) {
  RecordedTruth truth;
  const std::string b = read_all(file, "the twin's ground truth");
  if (b.size() < sizeof kTruthMagic + 4 || std::memcmp(b.data(), kTruthMagic, 8) != 0)
    throw std::runtime_error("replay: " + file + " is not a tracetwin truth file of format 5");
  std::uint32_t stored = 0;
  std::memcpy(&stored, b.data() + b.size() - 4, 4);
  const std::string body = b.substr(0, b.size() - 4);
  if (crc_of(body) != stored)
    throw std::runtime_error("replay: " + file + " is damaged (checksum mismatch) or truncated");
  std::size_t pos = sizeof kTruthMagic;
  auto fail = [&](const std::string& what) -> std::runtime_error {
    return std::runtime_error("replay: " + file + " at offset " + std::to_string(pos) + ": " + what);
  };
  auto get_n = [&](std::size_t unit) {
    std::uint64_t n = 0;
    if (body.size() - pos < sizeof n) throw fail("truncated");
    std::memcpy(&n, body.data() + pos, sizeof n);
    pos += sizeof n;
    if (n > (body.size() - pos) / unit) throw fail("a length of " + std::to_string(n) +
                                                   " runs past the end of the file");
    return n;
  };
  auto get_text = [&] {
    const auto n = get_n(1);
    std::string s(body.data() + pos, n);
    pos += n;
    return s;
  };
  auto get_points = [&] {
    core::Points p(get_n(3 * sizeof(double)));
    for (auto& v : p) {
      std::memcpy(v.data(), body.data() + pos, 3 * sizeof(double));
      pos += 3 * sizeof(double);
    }
    return p;
  };
  const std::string id = get_text();
  if (id != recording_id)
    throw std::runtime_error("replay: " + file + " is the truth of recording " + id +
                             ", not of this folder's recording " + recording_id);
  for (auto* c : {&truth.curve, &truth.curve_now}) {
    c->points = get_points();
    c->normals = get_points();
    if (c->normals.size() != c->points.size()) throw fail("a curve with fewer normals than points");
  }
  const core::Points tip = get_points();
  if (tip.size() != 2) throw fail("the pen tip and the tool's tip are not two points");
  if (tip[0].allFinite()) truth.pen_tip = tip[0];
  truth.tool_tcp = tip[1];
  const core::Points mount = get_points();
  if (mount.size() != 4) throw fail("the scanner mount is not a translation and three axes");
  truth.T_body_scanner.translation() = mount[0];
  for (int c = 0; c < 3; ++c) truth.T_body_scanner.linear().col(c) = mount[1 + c];
  if (!truth.T_body_scanner.matrix().allFinite() ||
      !truth.T_body_scanner.linear().isUnitary(1e-6))
    throw fail("the scanner mount is not a rotation");
  const core::Points cam = get_points();
  if (cam.size() != 2 || !cam[0].allFinite() || !cam[1].allFinite())
    throw fail("the depth camera's truth is not its focal scale, principal point and distortion");
  truth.depth_camera.focal_scale = cam[0].x();
  truth.depth_camera.principal_px = cam[0].tail<2>();
  truth.depth_camera.distortion_m = cam[1].x();
  std::map<std::string, core::Points> tcp;
  const auto runs = get_n(16);
  for (std::uint64_t k = 0; k < runs; ++k) {
    const std::string name = get_text();
    tcp[name] = get_points();
  }
  if (pos != body.size())
    throw fail(std::to_string(body.size() - pos) + " bytes after the truth's end");
  rec.set_tcp(std::move(tcp));
  return truth;
}

}  // namespace tracetwin::tools
