// Fuzz target for the simple_message (MotoROS) decoder: any byte stream must split into
// messages or throw DecodeError, and each message decode or throw DecodeError, never crash,
// read out of bounds or throw anything else. Built with AddressSanitizer and UBSan; seeded
// with every message the driver and the emulator exchange (fuzz_driver.hpp):
//   fuzz_simple_message [--iterations N] [--seed S]
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_driver.hpp"
#include "tracetwin/drivers/simple_message.hpp"

using namespace tracetwin::drivers::simple_message;

namespace {
std::uint64_t g_messages = 0, g_decoded = 0, g_rejected = 0;

void decode_one(const Message& m) {
  try {
    switch (m.header.msg_type) {
      case kRobotStatus:
        decode_status(m);
        break;
      case kJointTrajPtFull:
        decode_traj_point(m);
        break;
      case kJointFeedback:
        decode_feedback(m);
        break;
      case kMotoMotionCtrl:
        decode_ctrl(m);
        break;
      case kMotoMotionReply: {
        const MotionReply r = decode_reply(m);
        describe(r.result, r.subcode);
        command_name(r.command);
        break;
      }
      default:
        decode_reply(m);  // must refuse the type
    }
    ++g_decoded;
  } catch (const DecodeError&) {
    ++g_rejected;
  }
}

std::vector<tracetwin::fuzz::Bytes> seeds() {
  RobotStatus st;
  st.drives_powered = 1;
  JointTrajPtFull p;
  p.sequence = 3;
  p.valid_fields = 7;
  p.time = 0.5f;
  p.pos[0] = 0.1f;
  JointFeedback f;
  f.valid_fields = 6;
  MotionCtrl c;
  c.command = kStartTrajMode;
  MotionReply r;
  r.command = kJointTrajPtFull;
  r.result = kBusy;
  std::vector<tracetwin::fuzz::Bytes> out;
  for (const Message& m : {encode(st), encode(p), encode(f), encode(c), encode(r)})
    out.push_back(frame(m));
  // A stream of several messages, as a socket delivers them.
  tracetwin::fuzz::Bytes all;
  for (const auto& b : out) all.insert(all.end(), b.begin(), b.end());
  out.push_back(all);
  return out;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> buffer(data, data + size);
  try {
    while (auto m = take_message(buffer)) {
      ++g_messages;
      decode_one(*m);
    }
  } catch (const DecodeError&) {
    ++g_rejected;
  }
  return 0;
}

#ifndef TRACETWIN_LIBFUZZER
int main(int argc, char** argv) {
  const auto o = tracetwin::fuzz::parse_options(argc, argv, "fuzz_simple_message");
  return tracetwin::fuzz::run(
      "fuzz_simple_message", o, seeds(),
      [](tracetwin::fuzz::Bytes& b) {
        if (b.size() >= 4) {  // the length prefix made consistent with the bytes after it
          const auto n = static_cast<std::int32_t>(b.size() - 4);
          std::memcpy(b.data(), &n, 4);
        }
      },
      [] {
        return std::to_string(g_messages) + " messages, " + std::to_string(g_decoded) +
               " decodes, " + std::to_string(g_rejected) + " rejections";
      });
}
#endif
