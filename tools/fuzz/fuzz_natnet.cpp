// Fuzz target for the NatNet packet decoder: any datagram must decode or throw DecodeError,
// never crash, read out of bounds or throw anything else. Built with AddressSanitizer and
// UBSan. With clang and -DTRACETWIN_LIBFUZZER=ON it is a libFuzzer target; otherwise the
// main() below mutates valid packets of every kind and version (seeded, repeatable):
//   fuzz_natnet [--iterations N] [--seed S]
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fuzz_driver.hpp"
#include "tracetwin/drivers/natnet_protocol.hpp"

using namespace tracetwin::drivers::natnet;

namespace {
const Version kVersions[] = {{3, 0, 0, 0}, {3, 1, 0, 0}, {4, 0, 0, 0}, {4, 1, 0, 0}};
std::uint64_t g_decoded = 0, g_rejected = 0;

void decode_all(const std::uint8_t* data, std::size_t size) {
  Message m;
  try {
    m = split(data, size);
  } catch (const DecodeError&) {
    ++g_rejected;
    return;
  }
  for (const Version& v : kVersions) {
    try {
      switch (m.id) {
        case kFrameOfData:
          decode_frame(m.payload, v);
          break;
        case kModelDef:
          decode_model_def(m.payload, v);
          break;
        case kServerInfo:
          decode_server_info(m.payload);
          break;
        default:
          decode_string(m.payload);
          decode_connect_version(m.payload);
      }
      ++g_decoded;
    } catch (const DecodeError&) {
      ++g_rejected;
    }
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  decode_all(data, size);
  return 0;
}

#ifndef TRACETWIN_LIBFUZZER
namespace {
std::vector<tracetwin::fuzz::Bytes> seeds() {
  FrameOfData f;
  f.frame_number = 7;
  f.rigid_bodies.resize(3);
  for (int k = 0; k < 3; ++k) f.rigid_bodies[static_cast<std::size_t>(k)].id = k + 1;
  f.labeled_markers.resize(2);
  ModelDef md;
  md.marker_sets.push_back({"tool", {"a", "b"}});
  RigidBodyDescription d;
  d.name = "tool";
  d.id = 2;
  d.markers.resize(3);
  md.rigid_bodies.push_back(d);
  std::vector<tracetwin::fuzz::Bytes> out;
  for (const Version& v : kVersions) {
    out.push_back(pack(kFrameOfData, encode_frame(f, v)));
    out.push_back(pack(kModelDef, encode_model_def(md, v)));
  }
  ServerInfo info;
  info.application = "Motive";
  info.natnet = {4, 1, 0, 0};
  out.push_back(pack(kServerInfo, encode_server_info(info)));
  out.push_back(pack(kConnect, encode_connect({4, 1, 0, 0})));
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  const auto o = tracetwin::fuzz::parse_options(argc, argv, "fuzz_natnet");
  return tracetwin::fuzz::run(
      "fuzz_natnet", o, seeds(),
      [](tracetwin::fuzz::Bytes& p) {
        if (p.size() >= 4) {  // keep the header consistent with the new length
          const auto n = static_cast<std::uint16_t>(p.size() - 4);
          std::memcpy(p.data() + 2, &n, 2);
        }
      },
      [] {
        return std::to_string(g_decoded) + " decodes, " + std::to_string(g_rejected) +
               " rejections";
      });
}
#endif
