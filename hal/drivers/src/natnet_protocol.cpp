#include "tracetwin/drivers/natnet_protocol.hpp"

#include <cstring>

#include "wire.hpp"

namespace tracetwin::drivers::natnet {

namespace {
using Reader = wire::Reader<DecodeError>;
using wire::Writer;

constexpr std::size_t kConnectBytes = 270;  // "Ping", padding, version at 265..268 (+ '\0')
constexpr std::size_t kRigidBodyBytes = 38;

// A section's leading int32 (a count, or a MODELDEF dataset's type), then (4.1+) its byte size,
// patched once the section is written.
struct Section {
  std::size_t size_at = 0;
  bool sized = false;
};
Section begin_section(Writer& w, const Version& v, std::size_t lead) {
  w.put<std::int32_t>(static_cast<std::int32_t>(lead));
  Section s;
  if (v.has_byte_sizes()) {
    s.sized = true;
    s.size_at = w.size();
    w.put<std::int32_t>(0);
  }
  return s;
}
void end_section(Writer& w, const Section& s) {
  if (s.sized) w.patch_i32(s.size_at, static_cast<std::int32_t>(w.size() - s.size_at - 4));
}

// Reads a section header; returns the count and checks (4.1+) the byte size afterwards.
struct SectionReader {
  std::size_t count = 0;
  std::size_t start = 0;
  std::int64_t bytes = -1;
  const char* name = "";
};
SectionReader read_section(Reader& r, const Version& v, const char* name, std::size_t min_item) {
  SectionReader s;
  s.name = name;
  s.count = r.count(name, v.has_byte_sizes() ? 0 : min_item);
  if (v.has_byte_sizes()) {
    const auto b = r.get<std::int32_t>("byte size");
    if (b < 0 || static_cast<std::size_t>(b) > r.remaining()) {
      throw DecodeError(r.what() + ": " + name + " byte size " + std::to_string(b) +
                        " exceeds the " + std::to_string(r.remaining()) + " bytes left");
    }
    if (min_item > 0 && s.count > static_cast<std::size_t>(b) / min_item) {
      throw DecodeError(r.what() + ": " + std::to_string(s.count) + " " + name + " do not fit in " +
                        std::to_string(b) + " bytes");
    }
    s.bytes = b;
  }
  s.start = r.offset();
  return s;
}
void check_section(const Reader& r, const SectionReader& s) {
  if (s.bytes >= 0 && r.offset() - s.start != static_cast<std::size_t>(s.bytes)) {
    throw DecodeError(r.what() + ": " + s.name + " hold " + std::to_string(r.offset() - s.start) +
                      " bytes but the packet says " + std::to_string(s.bytes));
  }
}

void put_vec3(Writer& w, const std::array<float, 3>& a) {
  for (float x : a) w.put<float>(x);
}
std::array<float, 3> get_vec3(Reader& r, const char* f) {
  return {r.get<float>(f), r.get<float>(f), r.get<float>(f)};
}

void put_rigid_body(Writer& w, const RigidBody& b) {
  w.put<std::int32_t>(b.id);
  put_vec3(w, b.position);
  for (float q : b.quat) w.put<float>(q);
  w.put<float>(b.mean_error);
  w.put<std::int16_t>(b.params);
}
RigidBody get_rigid_body(Reader& r) {
  RigidBody b;
  b.id = r.get<std::int32_t>("rigid body id");
  b.position = get_vec3(r, "rigid body position");
  for (float& q : b.quat) q = r.get<float>("rigid body orientation");
  b.mean_error = r.get<float>("rigid body mean marker error");
  b.params = r.get<std::int16_t>("rigid body params");
  return b;
}

void put_rigid_body_desc(Writer& w, const RigidBodyDescription& d, const Version& v) {
  w.cstring(d.name);
  w.put<std::int32_t>(d.id);
  w.put<std::int32_t>(d.parent_id);
  put_vec3(w, d.offset);
  w.put<std::int32_t>(static_cast<std::int32_t>(d.markers.size()));
  for (const auto& m : d.markers) put_vec3(w, m.offset);
  for (const auto& m : d.markers) w.put<std::int32_t>(m.active_label);
  if (v.major >= 4)
    for (const auto& m : d.markers) w.cstring(m.name);
}
RigidBodyDescription get_rigid_body_desc(Reader& r, const Version& v) {
  RigidBodyDescription d;
  d.name = r.cstring("rigid body name");
  d.id = r.get<std::int32_t>("rigid body id");
  d.parent_id = r.get<std::int32_t>("rigid body parent id");
  d.offset = get_vec3(r, "rigid body offset");
  const std::size_t n = r.count("rigid body marker count", 16);
  d.markers.resize(n);
  for (auto& m : d.markers) m.offset = get_vec3(r, "marker offset");
  for (auto& m : d.markers) m.active_label = r.get<std::int32_t>("marker active label");
  if (v.major >= 4)
    for (auto& m : d.markers) m.name = r.cstring("marker name");
  return d;
}

void require_supported(const Version& v, const char* what) {
  if (!supported(v)) {
    throw DecodeError(std::string(what) + ": NatNet version " + v.str() +
                      " is not supported (this decoder reads 3.x and 4.x)");
  }
}
}  // namespace

std::string Version::str() const {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(build) + "." +
         std::to_string(revision);
}

bool supported(const Version& v) {
  return v.major == 3 || v.major == 4;
}

bool has_precision_timestamp(const Version& v) {
  return v.major > 4 || (v.major == 4 && v.minor >= 1);
}

Message split(const std::uint8_t* data, std::size_t size, bool allow_trailing) {
  if (size < 4) {
    throw DecodeError("NatNet packet: truncated header (" + std::to_string(size) + " bytes)");
  }
  Message m;
  std::uint16_t n = 0;
  std::memcpy(&m.id, data, 2);
  std::memcpy(&n, data + 2, 2);
  if (size < 4u + n) {
    throw DecodeError("NatNet packet " + std::to_string(m.id) + ": truncated, " +
                      std::to_string(size - 4) + " payload bytes of the " + std::to_string(n) +
                      " its header says");
  }
  if (size > 4u + n && !allow_trailing) {
    throw DecodeError("NatNet packet " + std::to_string(m.id) + ": oversized, " +
                      std::to_string(size - 4) + " payload bytes where its header says " +
                      std::to_string(n));
  }
  m.payload.assign(data + 4, data + 4 + n);
  return m;
}

std::vector<std::uint8_t> pack(std::uint16_t id, const std::vector<std::uint8_t>& payload) {
  if (payload.size() > 65535) {
    throw std::length_error("NatNet message " + std::to_string(id) + ": payload of " +
                            std::to_string(payload.size()) + " bytes exceeds 65535");
  }
  Writer w;
  w.put<std::uint16_t>(id);
  w.put<std::uint16_t>(static_cast<std::uint16_t>(payload.size()));
  w.bytes(payload.data(), payload.size());
  return std::move(w.data());
}

std::vector<std::uint8_t> encode_connect(const Version& v) {
  std::vector<std::uint8_t> p(kConnectBytes + 1, 0);
  std::memcpy(p.data(), "Ping", 4);
  p[265] = v.major;
  p[266] = v.minor;
  p[267] = v.build;
  p[268] = v.revision;
  return p;
}

Version decode_connect_version(const std::vector<std::uint8_t>& p) {
  if (p.size() < 269) return {};  // an old client: no version asked for
  return {p[265], p[266], p[267], p[268]};
}

std::vector<std::uint8_t> encode_server_info(const ServerInfo& info) {
  Writer w;
  std::uint8_t name[256] = {};
  std::memcpy(name, info.application.data(), std::min<std::size_t>(255, info.application.size()));
  w.bytes(name, 256);
  w.bytes(info.app_version.data(), 4);
  const std::uint8_t nv[4] = {info.natnet.major, info.natnet.minor, info.natnet.build,
                              info.natnet.revision};
  w.bytes(nv, 4);
  if (info.natnet.major >= 3) {
    w.put<std::uint64_t>(info.clock_frequency);
    w.put<std::uint16_t>(info.data_port);
    w.put<std::uint8_t>(info.multicast ? 1 : 0);
    w.bytes(info.multicast_group.data(), 4);
  }
  return std::move(w.data());
}

std::vector<std::uint8_t> encode_echo_response(std::uint64_t request_stamp,
                                               std::uint64_t server_ticks) {
  Writer w;
  w.put<std::uint64_t>(request_stamp);
  w.put<std::uint64_t>(server_ticks);
  return std::move(w.data());
}

ServerInfo decode_server_info(const std::vector<std::uint8_t>& p) {
  if (p.size() < 264) {
    throw DecodeError("NatNet SERVERINFO: truncated (" + std::to_string(p.size()) +
                      " bytes, expected at least 264)");
  }
  ServerInfo s;
  const char* name = reinterpret_cast<const char*>(p.data());
  s.application.assign(name, strnlen(name, 256));
  std::memcpy(s.app_version.data(), p.data() + 256, 4);
  s.natnet = {p[260], p[261], p[262], p[263]};
  if (p.size() >= 279) {  // sSender_Server's connection part (NatNet 3.0+)
    std::memcpy(&s.clock_frequency, p.data() + 264, 8);
    std::memcpy(&s.data_port, p.data() + 272, 2);
    s.multicast = p[274] != 0;
    std::memcpy(s.multicast_group.data(), p.data() + 275, 4);
  }
  return s;
}

std::vector<std::uint8_t> encode_string(const std::string& s) {
  Writer w;
  w.cstring(s);
  return std::move(w.data());
}

std::string decode_string(const std::vector<std::uint8_t>& p) {
  if (p.empty()) return {};
  const char* c = reinterpret_cast<const char*>(p.data());
  return std::string(c, strnlen(c, p.size()));
}

std::vector<std::uint8_t> encode_model_def(const ModelDef& m, const Version& v) {
  require_supported(v, "NatNet MODELDEF");
  Writer w;
  w.put<std::int32_t>(static_cast<std::int32_t>(m.marker_sets.size() + m.rigid_bodies.size()));
  for (const auto& ms : m.marker_sets) {
    const Section s = begin_section(w, v, 0);  // dataset type 0, then its byte size (4.1)
    w.cstring(ms.name);
    w.put<std::int32_t>(static_cast<std::int32_t>(ms.markers.size()));
    for (const auto& n : ms.markers) w.cstring(n);
    end_section(w, s);
  }
  for (const auto& rb : m.rigid_bodies) {
    const Section s = begin_section(w, v, 1);  // type 1: a rigid body
    put_rigid_body_desc(w, rb, v);
    end_section(w, s);
  }
  return std::move(w.data());
}

ModelDef decode_model_def(const std::vector<std::uint8_t>& p, const Version& v) {
  require_supported(v, "NatNet MODELDEF");
  Reader r(p.data(), p.size(), "NatNet MODELDEF");
  ModelDef m;
  const std::size_t n = r.count("dataset count", 4);
  for (std::size_t i = 0; i < n; ++i) {
    const auto type = r.get<std::int32_t>("dataset type");
    std::int64_t bytes = -1;
    if (v.has_byte_sizes()) {
      const auto b = r.get<std::int32_t>("dataset byte size");
      if (b < 0 || static_cast<std::size_t>(b) > r.remaining()) {
        throw DecodeError("NatNet MODELDEF: dataset " + std::to_string(i) + " byte size " +
                          std::to_string(b) + " exceeds the packet");
      }
      bytes = b;
    }
    const std::size_t start = r.offset();
    if (type == 0) {
      MarkerSetDescription ms;
      ms.name = r.cstring("marker set name");
      const std::size_t k = r.count("marker set marker count", 1);
      for (std::size_t j = 0; j < k; ++j) ms.markers.push_back(r.cstring("marker name"));
      m.marker_sets.push_back(std::move(ms));
    } else if (type == 1) {
      m.rigid_bodies.push_back(get_rigid_body_desc(r, v));
    } else if (type == 2 && bytes < 0) {  // a skeleton: its bones are rigid body descriptions
      r.cstring("skeleton name");
      r.get<std::int32_t>("skeleton id");
      const std::size_t k = r.count("skeleton bone count", 24);
      for (std::size_t j = 0; j < k; ++j) get_rigid_body_desc(r, v);
      ++m.skipped;
    } else if (bytes >= 0) {
      r.skip(static_cast<std::size_t>(bytes), "dataset");
      ++m.skipped;
    } else {
      throw DecodeError("NatNet MODELDEF: dataset " + std::to_string(i) + " has type " +
                        std::to_string(type) + ", which NatNet " + v.str() +
                        " gives no size for; cannot skip it");
    }
    if (bytes >= 0 && r.offset() - start != static_cast<std::size_t>(bytes)) {
      throw DecodeError("NatNet MODELDEF: dataset " + std::to_string(i) + " holds " +
                        std::to_string(r.offset() - start) + " bytes but the packet says " +
                        std::to_string(bytes));
    }
  }
  if (r.remaining() != 0) {
    throw DecodeError("NatNet MODELDEF: " + std::to_string(r.remaining()) +
                      " bytes after the last dataset");
  }
  return m;
}

std::vector<std::uint8_t> encode_frame(const FrameOfData& f, const Version& v) {
  require_supported(v, "NatNet FRAMEOFDATA");
  Writer w;
  w.put<std::int32_t>(f.frame_number);
  end_section(w, begin_section(w, v, 0));  // marker sets
  end_section(w, begin_section(w, v, 0));  // legacy (unlabelled) markers
  {
    const Section s = begin_section(w, v, f.rigid_bodies.size());
    for (const auto& b : f.rigid_bodies) put_rigid_body(w, b);
    end_section(w, s);
  }
  end_section(w, begin_section(w, v, 0));                          // skeletons
  if (v.has_byte_sizes()) end_section(w, begin_section(w, v, 0));  // assets
  {
    const Section s = begin_section(w, v, f.labeled_markers.size());
    for (const auto& m : f.labeled_markers) {
      w.put<std::int32_t>(m.id);
      put_vec3(w, m.position);
      w.put<float>(m.size);
      w.put<std::int16_t>(m.params);
      w.put<float>(m.residual);
    }
    end_section(w, s);
  }
  end_section(w, begin_section(w, v, 0));  // force plates
  end_section(w, begin_section(w, v, 0));  // devices
  w.put<std::uint32_t>(f.timecode);
  w.put<std::uint32_t>(f.timecode_sub);
  w.put<double>(f.timestamp);
  w.put<std::uint64_t>(f.stamp_mid_exposure);
  w.put<std::uint64_t>(f.stamp_data_received);
  w.put<std::uint64_t>(f.stamp_transmit);
  if (has_precision_timestamp(v)) {
    w.put<std::uint32_t>(f.precision_seconds);
    w.put<std::uint32_t>(f.precision_fraction);
  }
  w.put<std::int16_t>(f.params);
  w.put<std::int32_t>(0);  // end of data tag
  return std::move(w.data());
}

FrameOfData decode_frame(const std::vector<std::uint8_t>& p, const Version& v) {
  require_supported(v, "NatNet FRAMEOFDATA");
  Reader r(p.data(), p.size(), "NatNet FRAMEOFDATA");
  FrameOfData f;
  f.frame_number = r.get<std::int32_t>("frame number");
  {
    const auto s = read_section(r, v, "marker sets", 5);
    for (std::size_t i = 0; i < s.count; ++i) {
      r.cstring("marker set name");
      const std::size_t k = r.count("marker set marker count", 12);
      r.skip(12 * k, "marker set markers");
    }
    f.marker_sets = static_cast<int>(s.count);
    check_section(r, s);
  }
  {
    const auto s = read_section(r, v, "legacy markers", 12);
    r.skip(12 * s.count, "legacy markers");
    f.legacy_markers = static_cast<int>(s.count);
    check_section(r, s);
  }
  {
    const auto s = read_section(r, v, "rigid bodies", kRigidBodyBytes);
    for (std::size_t i = 0; i < s.count; ++i) f.rigid_bodies.push_back(get_rigid_body(r));
    check_section(r, s);
  }
  {
    const auto s = read_section(r, v, "skeletons", 8);
    for (std::size_t i = 0; i < s.count; ++i) {
      r.get<std::int32_t>("skeleton id");
      const std::size_t k = r.count("skeleton rigid body count", kRigidBodyBytes);
      for (std::size_t j = 0; j < k; ++j) get_rigid_body(r);
    }
    f.skeletons = static_cast<int>(s.count);
    check_section(r, s);
  }
  if (v.has_byte_sizes()) {
    const auto s = read_section(r, v, "assets", 12);
    for (std::size_t i = 0; i < s.count; ++i) {
      r.get<std::int32_t>("asset id");
      const std::size_t nb = r.count("asset rigid body count", kRigidBodyBytes);
      for (std::size_t j = 0; j < nb; ++j) get_rigid_body(r);
      const std::size_t nm = r.count("asset marker count", 26);
      r.skip(26 * nm, "asset markers");
    }
    f.assets = static_cast<int>(s.count);
    check_section(r, s);
  }
  {
    const auto s = read_section(r, v, "labeled markers", 26);
    for (std::size_t i = 0; i < s.count; ++i) {
      LabeledMarker m;
      m.id = r.get<std::int32_t>("labeled marker id");
      m.position = get_vec3(r, "labeled marker position");
      m.size = r.get<float>("labeled marker size");
      m.params = r.get<std::int16_t>("labeled marker params");
      m.residual = r.get<float>("labeled marker residual");
      f.labeled_markers.push_back(m);
    }
    check_section(r, s);
  }
  for (const char* what : {"force plates", "devices"}) {
    const auto s = read_section(r, v, what, 8);
    for (std::size_t i = 0; i < s.count; ++i) {
      r.get<std::int32_t>("id");
      const std::size_t channels = r.count("channel count", 4);
      for (std::size_t c = 0; c < channels; ++c) {
        const std::size_t frames = r.count("channel frame count", 4);
        r.skip(4 * frames, "channel frames");
      }
    }
    (std::string(what) == "devices" ? f.devices : f.force_plates) = static_cast<int>(s.count);
    check_section(r, s);
  }
  f.timecode = r.get<std::uint32_t>("timecode");
  f.timecode_sub = r.get<std::uint32_t>("timecode sub");
  f.timestamp = r.get<double>("timestamp");
  f.stamp_mid_exposure = r.get<std::uint64_t>("mid-exposure stamp");
  f.stamp_data_received = r.get<std::uint64_t>("data received stamp");
  f.stamp_transmit = r.get<std::uint64_t>("transmit stamp");
  if (has_precision_timestamp(v)) {
    f.precision_seconds = r.get<std::uint32_t>("precision timestamp");
    f.precision_fraction = r.get<std::uint32_t>("precision timestamp fraction");
  }
  f.params = r.get<std::int16_t>("frame params");
  r.get<std::int32_t>("end of data tag");
  if (r.remaining() != 0) {
    throw DecodeError("NatNet FRAMEOFDATA: " + std::to_string(r.remaining()) +
                      " bytes after the end of data (wrong version or corrupt)");
  }
  return f;
}

}  // namespace tracetwin::drivers::natnet
