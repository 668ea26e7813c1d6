// NatNet: the packet codec (3.x, 4.0, 4.1), bad packets, and the driver against the server
// end over loopback, fed by the simulated tracker (REFERENCE.md §5).
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstring>
#include <limits>
#include <random>
#include <thread>

#include "tracetwin/drivers/natnet.hpp"
#include "tracetwin/sim/sim_tracker.hpp"
#include "tracetwin/sim/world.hpp"

using namespace tracetwin;
using namespace tracetwin::drivers;

namespace {
const natnet::Version kV30{3, 0, 0, 0}, kV40{4, 0, 0, 0}, kV41{4, 1, 0, 0};

natnet::FrameOfData sample_frame() {
  natnet::FrameOfData f;
  f.frame_number = 4711;
  for (int k = 0; k < 3; ++k) {
    natnet::RigidBody b;
    b.id = k + 1;
    b.position = {0.1f * k, -0.25f, 1.5f + k};
    b.quat = {0.0f, 0.0f, std::sin(0.1f * k), std::cos(0.1f * k)};
    b.mean_error = 1e-4f * k;
    b.params = k == 2 ? 0 : 1;
    f.rigid_bodies.push_back(b);
  }
  natnet::LabeledMarker m;
  m.id = (1 << 16) | 3;
  m.position = {0.5f, 0.25f, 0.125f};
  m.size = 0.0095f;
  m.params = 4;
  m.residual = 2e-4f;
  f.labeled_markers.push_back(m);
  f.timestamp = 12.345678901;
  f.stamp_transmit = 99;
  f.params = 1;
  return f;
}

int free_udp_port() {
  UdpSocket s("127.0.0.1", 0);
  return s.local_port();
}
}  // namespace

TEST(NatNetCodec, FrameRoundTripsInEveryVersion) {
  const natnet::FrameOfData f = sample_frame();
  for (const auto& v : {kV30, kV40, kV41}) {
    const auto bytes = natnet::pack(natnet::kFrameOfData, natnet::encode_frame(f, v));
    const natnet::Message m = natnet::split(bytes.data(), bytes.size());
    ASSERT_EQ(m.id, natnet::kFrameOfData);
    const natnet::FrameOfData g = natnet::decode_frame(m.payload, v);
    EXPECT_EQ(g.frame_number, 4711);
    ASSERT_EQ(g.rigid_bodies.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(g.rigid_bodies[k].id, f.rigid_bodies[k].id);
      EXPECT_EQ(g.rigid_bodies[k].position, f.rigid_bodies[k].position);
      EXPECT_EQ(g.rigid_bodies[k].quat, f.rigid_bodies[k].quat);
      EXPECT_EQ(g.rigid_bodies[k].tracking_valid(), k != 2);
    }
    ASSERT_EQ(g.labeled_markers.size(), 1u);
    EXPECT_EQ(g.labeled_markers[0].position, f.labeled_markers[0].position);
    EXPECT_DOUBLE_EQ(g.timestamp, f.timestamp);
    EXPECT_EQ(g.stamp_transmit, 99u);
    EXPECT_TRUE(g.recording());
  }
  // 3.0 and 4.0 frames of this content are the same size; 4.1 adds the precision timestamp
  // (8 bytes: only from 4.1 on, as NaturalPoint's library reads it), a byte size after each
  // of the seven section counts (28) and the asset section (count and byte size, 8).
  const auto n30 = natnet::encode_frame(f, kV30).size(), n40 = natnet::encode_frame(f, kV40).size(),
             n41 = natnet::encode_frame(f, kV41).size();
  EXPECT_EQ(n40, n30);
  EXPECT_EQ(n41 - n40, 8u + 7u * 4u + 8u);
}

TEST(NatNetCodec, RigidBodyIsThirtyEightBytes) {
  natnet::FrameOfData f;
  const auto empty = natnet::encode_frame(f, kV30).size();
  f.rigid_bodies.resize(2);
  EXPECT_EQ(natnet::encode_frame(f, kV30).size() - empty, 2u * 38u);
}

TEST(NatNetCodec, ModelDefRoundTripsAndServerInfoCarriesTheVersion) {
  natnet::ModelDef m = model_def({"pen", "tool"});
  m.rigid_bodies[1].markers = {{{0.01f, 0.0f, 0.0f}, 7, "m1"}, {{0.0f, 0.02f, 0.0f}, 8, "m2"}};
  m.marker_sets.push_back({"tool", {"tool_1", "tool_2"}});
  for (const auto& v : {kV30, kV41}) {
    const natnet::ModelDef g = natnet::decode_model_def(natnet::encode_model_def(m, v), v);
    ASSERT_EQ(g.rigid_bodies.size(), 2u);
    EXPECT_EQ(g.rigid_bodies[1].name, "tool");
    EXPECT_EQ(g.rigid_bodies[1].id, 2);
    ASSERT_EQ(g.rigid_bodies[1].markers.size(), 2u);
    EXPECT_EQ(g.rigid_bodies[1].markers[1].active_label, 8);
    EXPECT_EQ(g.rigid_bodies[1].markers[1].name, v.major >= 4 ? "m2" : "");
    ASSERT_EQ(g.marker_sets.size(), 1u);
    EXPECT_EQ(g.marker_sets[0].markers[1], "tool_2");
  }
  natnet::ServerInfo info;
  info.application = "Motive";
  info.natnet = kV41;
  const natnet::ServerInfo back = natnet::decode_server_info(natnet::encode_server_info(info));
  EXPECT_EQ(back.application, "Motive");
  EXPECT_EQ(back.natnet.major, 4);
  EXPECT_EQ(back.natnet.minor, 1);
  EXPECT_EQ(natnet::decode_connect_version(natnet::encode_connect(kV41)).minor, 1);
}

TEST(NatNetCodec, TruncatedOversizedAndWrongVersionPacketsAreRejected) {
  const auto payload = natnet::encode_frame(sample_frame(), kV41);
  const auto bytes = natnet::pack(natnet::kFrameOfData, payload);
  // Every truncation of the datagram, and every truncation of the payload with a header
  // that agrees with it, is a DecodeError: never a crash, never a frame.
  for (std::size_t n = 0; n < bytes.size(); ++n)
    EXPECT_THROW(natnet::split(bytes.data(), n), natnet::DecodeError) << n;
  for (std::size_t n = 0; n < payload.size(); ++n) {
    const std::vector<std::uint8_t> cut(payload.begin(), payload.begin() + static_cast<long>(n));
    EXPECT_THROW(natnet::decode_frame(cut, kV41), natnet::DecodeError) << n;
  }
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_THROW(natnet::split(longer.data(), longer.size()), natnet::DecodeError);
  auto padded = payload;
  padded.insert(padded.end(), 8, 0);
  EXPECT_THROW(natnet::decode_frame(padded, kV41), natnet::DecodeError);
  // A 4.1 frame read as 3.0 or 4.0, a 3.0 frame read as 4.1, and versions 2.x / 5.x.
  EXPECT_THROW(natnet::decode_frame(payload, kV30), natnet::DecodeError);
  EXPECT_THROW(natnet::decode_frame(payload, kV40), natnet::DecodeError);
  EXPECT_THROW(natnet::decode_frame(natnet::encode_frame(sample_frame(), kV30), kV41),
               natnet::DecodeError);
  EXPECT_THROW(natnet::decode_frame(payload, natnet::Version{2, 9, 0, 0}), natnet::DecodeError);
  EXPECT_THROW(natnet::decode_frame(payload, natnet::Version{5, 0, 0, 0}), natnet::DecodeError);
  // A count that claims more than the packet holds.
  auto lying = payload;
  const std::int32_t huge = 1 << 30;
  std::memcpy(lying.data() + 4, &huge, 4);  // the marker set count
  try {
    natnet::decode_frame(lying, kV41);
    ADD_FAILURE() << "a marker set count of 2^30 was accepted";
  } catch (const natnet::DecodeError& e) {
    EXPECT_NE(std::string(e.what()).find("marker sets"), std::string::npos) << e.what();
  }
}

TEST(NatNetCodec, LeftHandedConversionIsTheThesisZMirror) {
  natnet::RigidBody b;
  b.position = {0.1f, 0.2f, 0.3f};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  b.quat = {float(q.x()), float(q.y()), float(q.z()), float(q.w())};
  natnet::RigidBody m = b;
  mirror_z(m);
  EXPECT_FLOAT_EQ(m.position[2], -0.3f);
  // The rotation of the mirrored quaternion is M R M with M = diag(1, 1, -1).
  const Eigen::Quaterniond qm(m.quat[3], m.quat[0], m.quat[1], m.quat[2]);
  const Eigen::Matrix3d M = Eigen::Vector3d(1, 1, -1).asDiagonal();
  EXPECT_LT((qm.toRotationMatrix() - M * q.toRotationMatrix() * M).norm(), 1e-6);
  mirror_z(m);
  EXPECT_EQ(m.position, b.position);
  EXPECT_EQ(m.quat, b.quat);
}

namespace {
// Serves the simulated tracker over NatNet on a free port from a thread; the test's client
// reads from it.
// The test scene's two pens, tracked.
struct TwoPens {
  std::shared_ptr<sim::World> world;
  std::unique_ptr<sim::SimTracker> tracker;
  TwoPens() {
    sim::WorldConfig c;
    c.cell_model = std::string(TRACETWIN_TEST_DATA) + "/tracker_scene.xml";
    world = std::make_shared<sim::World>(c);
    sim::TrackerSettings ts;
    ts.bodies = {{"pen", "pen", "pen_m"}, {"sympen", "sympen", "sympen_m"}};
    tracker = std::make_unique<sim::SimTracker>(world, ts);
  }
};

struct Loopback : TwoPens {
  std::unique_ptr<NatNetServer> server;
  std::vector<hal::TrackerFrame> sent;
  std::atomic<bool> stop{false};
  std::thread thread;

  Loopback(const natnet::Version& v, bool left_handed) {
    NatNetServerSettings ss;
    ss.command_port = free_udp_port();
    ss.data_port = 0;  // any free port (tests run side by side)
    ss.version = v;
    ss.left_handed = left_handed;
    server = std::make_unique<NatNetServer>(ss, model_def(tracker->body_names()));
  }
  std::atomic<bool> go{false};  // set once the client has connected and read the models
  void start(int frames) {
    thread = std::thread([this, frames] {
      while (!go && !stop) server->poll(0.01);
      for (int k = 0; k < frames && !stop; ++k) {
        const hal::TrackerFrame f = tracker->next_frame();
        sent.push_back(f);
        server->publish(to_natnet(f));
        server->poll(0.002);
      }
      while (!stop) server->poll(0.01);
    });
  }
  ~Loopback() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
};

NatNetSettings client_for(const Loopback& l, bool left_handed) {
  NatNetSettings s;
  s.command_port = l.server->command_port();
  s.left_handed = left_handed;
  s.max_backlog_s = 60.0;  // every frame, even when this machine is slow
  s.bodies = {{"pen", "pen"}, {"sympen", "sympen"}};
  return s;
}
// A client connected to l (the server answers its requests while it connects), and the
// server stopped: the test sends its own datagrams to the client's port.
std::unique_ptr<NatNetTracker> connected_client(Loopback& l) {
  std::thread serve([&] {
    while (!l.stop) l.server->poll(0.01);
  });
  auto client = std::make_unique<NatNetTracker>(client_for(l, false));
  l.stop = true;
  serve.join();
  return client;
}
}  // namespace

TEST(NatNetDriver, PosesOverLoopbackEqualTheSimulatorsToFloatPrecision) {
  for (const auto& v : {kV30, kV41}) {
    for (bool left : {false, true}) {
      Loopback l(v, left);
      l.start(60);
      NatNetTracker client(client_for(l, left));
      l.go = true;
      EXPECT_EQ(client.server_info().natnet.minor, v.minor);
      std::vector<hal::TrackerFrame> got;
      for (int k = 0; k < 60; ++k) got.push_back(client.next_frame());
      l.stop = true;
      l.thread.join();
      ASSERT_EQ(l.sent.size(), 60u);
      int valid = 0;
      for (std::size_t k = 0; k < got.size(); ++k) {
        const auto& a = l.sent[k];
        const auto& b = got[k];
        EXPECT_EQ(a.frame_number, b.frame_number);
        EXPECT_DOUBLE_EQ(a.time_s, b.time_s);
        for (std::size_t j = 0; j < 2; ++j) {
          ASSERT_EQ(a.bodies[j].valid, b.bodies[j].valid);
          if (!a.bodies[j].valid) continue;
          ++valid;
          // float32 on the wire: 2^-24 relative, so < 0.2 µm at 2 m and < 1e-6 in rotation.
          EXPECT_LT((a.bodies[j].pose.translation() - b.bodies[j].pose.translation()).norm(), 2e-7);
          EXPECT_LT((a.bodies[j].pose.linear() - b.bodies[j].pose.linear()).norm(), 1e-6);
        }
      }
      EXPECT_GT(valid, 60);
      EXPECT_EQ(client.stats().rejected, 0u);
    }
  }
}

TEST(NatNetDriver, BadPacketsOnTheWireAreCountedAndSkipped) {
  Loopback l(kV41, false);
  auto connected = connected_client(l);
  NatNetTracker& client = *connected;
  // Truncated, oversized and a 3.0 frame sent to the client's port, then a good frame.
  const auto good = natnet::pack(natnet::kFrameOfData, natnet::encode_frame(sample_frame(), kV41));
  auto truncated = good;
  truncated.resize(good.size() / 2);
  auto oversized = good;
  oversized.push_back(1);
  const auto old = natnet::pack(natnet::kFrameOfData, natnet::encode_frame(sample_frame(), kV30));
  UdpSocket sender("127.0.0.1", 0);
  const Endpoint to = endpoint("127.0.0.1", client.local_port());
  for (const auto& p : {truncated, oversized, old}) sender.send_to(to, p);
  sender.send_to(to, natnet::pack(natnet::kFrameOfData,
                                  natnet::encode_frame(to_natnet(l.tracker->next_frame()), kV41)));
  const hal::TrackerFrame f = client.next_frame();
  EXPECT_EQ(f.bodies.size(), 2u);
  EXPECT_EQ(client.stats().rejected, 3u) << client.stats().last_error;
  EXPECT_EQ(client.stats().frames, 1u);
  EXPECT_NE(client.stats().last_error.find("FRAMEOFDATA"), std::string::npos)
      << client.stats().last_error;
}

TEST(NatNetDriver, AMissingRigidBodyIsNamedAtConnect) {
  Loopback l(kV41, false);
  l.start(0);
  NatNetSettings s = client_for(l, false);
  s.bodies = {{"pen", "pen"}, {"work", "work_platform"}};
  try {
    NatNetTracker client(s);
    ADD_FAILURE() << "connected although Motive streams no 'work_platform'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("work_platform"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("pen, sympen"), std::string::npos) << e.what();
  }
}

TEST(NatNetDriver, NoServerIsAClearError) {
  NatNetSettings s;
  s.command_port = free_udp_port();
  s.timeout_s = 0.3;
  try {
    NatNetTracker client(s);
    ADD_FAILURE() << "connected to nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no SERVERINFO"), std::string::npos) << e.what();
  }
}

TEST(NatNetDriver, MulticastStreamOverLoopback) {
  TwoPens pens;
  sim::SimTracker& tracker = *pens.tracker;
  NatNetServerSettings ss;
  ss.command_port = free_udp_port();
  ss.data_port = free_udp_port();
  ss.multicast = true;
  NatNetServer server(ss, model_def(tracker.body_names()));
  std::atomic<bool> stop{false}, go{false};
  std::vector<hal::TrackerFrame> sent;
  std::thread serve([&] {
    while (!go && !stop) server.poll(0.01);
    for (int k = 0; k < 30 && !stop; ++k) {
      sent.push_back(tracker.next_frame());
      server.publish(to_natnet(sent.back()));
      server.poll(0.003);
    }
    while (!stop) server.poll(0.01);
  });
  NatNetSettings s;
  s.command_port = ss.command_port;
  s.data_port = ss.data_port;
  s.multicast = true;
  s.max_backlog_s = 60.0;
  s.bodies = {{"pen", "pen"}, {"sympen", "sympen"}};
  NatNetTracker client(s);
  go = true;
  std::vector<hal::TrackerFrame> got;
  for (int k = 0; k < 30; ++k) got.push_back(client.next_frame());
  stop = true;
  serve.join();
  EXPECT_EQ(server.clients(), 0u);  // multicast: no unicast session
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].frame_number, sent[k].frame_number);
    if (sent[k].bodies[0].valid) {
      EXPECT_LT((got[k].bodies[0].pose.translation() - sent[k].bodies[0].pose.translation()).norm(),
                2e-7);
    }
  }
}

TEST(NatNetDriver, ANonFiniteOrFarPoseIsNotValid) {
  // A server that marks NaN and -5.9e39 mm positions valid: the driver does not believe it.
  Loopback l(kV41, false);
  auto connected = connected_client(l);
  NatNetTracker& client = *connected;
  UdpSocket sender("127.0.0.1", 0);
  const Endpoint to = endpoint("127.0.0.1", client.local_port());
  natnet::FrameOfData raw = to_natnet(l.tracker->next_frame());
  ASSERT_FALSE(raw.rigid_bodies.empty());
  ASSERT_TRUE(raw.rigid_bodies[0].tracking_valid());
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), -5.9e36f};
  for (float v : bad) {
    natnet::FrameOfData f = raw;
    f.rigid_bodies[0].position[1] = v;
    sender.send_to(to, natnet::pack(natnet::kFrameOfData, natnet::encode_frame(f, kV41)));
  }
  for (int k = 0; k < 2; ++k) {
    const hal::TrackerFrame f = client.next_frame();
    ASSERT_EQ(f.bodies.size(), 2u);
    EXPECT_FALSE(f.bodies[0].valid) << "frame " << k;
  }
  EXPECT_EQ(client.stats().implausible, 2u);
}

TEST(NatNetServer, SpeaksAsMotive) {
  // Unicast frames leave from the data port (NaturalPoint's library drops any other); an empty
  // request sent as NaturalPoint's NatNetClient.py does (header + one NUL) is answered; only
  // 4.1 frames carry the precision timestamp.
  Loopback l(kV41, false);
  UdpSocket raw("127.0.0.1", 0);
  const Endpoint server = endpoint("127.0.0.1", l.server->command_port());
  auto with_nul = [](std::uint16_t id) {
    auto b = natnet::pack(id, {});
    b.push_back(0);
    return b;
  };
  raw.send_to(server, natnet::pack(natnet::kConnect, natnet::encode_connect({4, 1, 0, 0})));
  raw.send_to(server, with_nul(natnet::kRequestModelDef));
  l.server->poll(0.5);
  l.server->poll(0.05);
  std::vector<std::uint16_t> ids;
  for (int k = 0; k < 2; ++k) {
    Endpoint from;
    const auto d = raw.receive(1.0, &from);
    ASSERT_TRUE(d) << "no reply " << k;
    EXPECT_EQ(from.port, l.server->command_port());
    ids.push_back(natnet::split(d->data(), d->size()).id);
  }
  EXPECT_EQ(ids, (std::vector<std::uint16_t>{natnet::kServerInfo, natnet::kModelDef}));
  EXPECT_EQ(l.server->rejected(), 0u);
  l.server->publish(to_natnet(l.tracker->next_frame()));
  Endpoint from;
  const auto frame = raw.receive(1.0, &from);
  ASSERT_TRUE(frame);
  EXPECT_EQ(natnet::split(frame->data(), frame->size()).id, natnet::kFrameOfData);
  EXPECT_EQ(from.port, l.server->data_port());
  EXPECT_NE(l.server->data_port(), l.server->command_port());
  EXPECT_FALSE(natnet::has_precision_timestamp(kV40));
  EXPECT_TRUE(natnet::has_precision_timestamp(kV41));
}

TEST(NatNetServer, AReplyTooLargeToSendFailsThatRequestOnly) {
  // A command whose answer cannot fit in a datagram (an echo of a 65 kB request) is counted as
  // rejected; the server goes on answering (before, the send error ended `serve`).
  Loopback l(kV41, false);
  l.server->on_command = [](const std::string& cmd) { return "echo: " + cmd + cmd; };
  UdpSocket raw("127.0.0.1", 0);
  const Endpoint server = endpoint("127.0.0.1", l.server->command_port());
  // The largest request UDP carries over IPv4 (65,507 bytes with its header), and one whose
  // echo alone would not fit.
  raw.send_to(server, natnet::pack(natnet::kRequest,
                                   natnet::encode_string(std::string(65507 - 4 - 1, 'x'))));
  EXPECT_NO_THROW(l.server->poll(0.5));
  raw.send_to(server,
              natnet::pack(natnet::kRequest, natnet::encode_string(std::string(40000, 'x'))));
  EXPECT_NO_THROW(l.server->poll(0.5));
  EXPECT_EQ(l.server->rejected(), 2u);
  raw.send_to(server, natnet::pack(natnet::kRequest, natnet::encode_string("FrameRate")));
  l.server->poll(0.5);
  const auto d = raw.receive(1.0);
  ASSERT_TRUE(d);
  EXPECT_EQ(natnet::split(d->data(), d->size()).id, natnet::kResponse);
}

TEST(NatNetServer, UnicastClientsBeyondItsLimitAreToldSo) {
  sim::WorldConfig c;
  c.cell_model = std::string(TRACETWIN_TEST_DATA) + "/tracker_scene.xml";
  auto world = std::make_shared<sim::World>(c);
  sim::TrackerSettings ts;
  ts.bodies = {{"pen", "pen", "pen_m"}};
  sim::SimTracker tracker(world, ts);
  NatNetServerSettings ss;
  ss.command_port = free_udp_port();
  ss.data_port = 0;
  ss.max_clients = 2;
  NatNetServer server(ss, model_def(tracker.body_names()));
  std::vector<std::unique_ptr<UdpSocket>> clients;
  std::vector<std::uint16_t> answers;
  for (int k = 0; k < 3; ++k) {
    clients.push_back(std::make_unique<UdpSocket>("127.0.0.1", 0));
    clients.back()->send_to(endpoint("127.0.0.1", ss.command_port),
                            natnet::pack(natnet::kConnect, natnet::encode_connect({4, 1, 0, 0})));
    server.poll(1.0);
    const auto d = clients.back()->receive(1.0);
    ASSERT_TRUE(d);
    const auto m = natnet::split(d->data(), d->size());
    answers.push_back(m.id);
    if (k == 2) {
      EXPECT_NE(natnet::decode_string(m.payload).find("at most 2 unicast clients"),
                std::string::npos);
    }
  }
  EXPECT_EQ(answers, (std::vector<std::uint16_t>{natnet::kServerInfo, natnet::kServerInfo,
                                                 natnet::kMessageString}));
  EXPECT_EQ(server.clients(), 2u);
  // A client already known may connect again (a restarted session), within the limit.
  clients[0]->send_to(endpoint("127.0.0.1", ss.command_port),
                      natnet::pack(natnet::kConnect, natnet::encode_connect({4, 1, 0, 0})));
  server.poll(1.0);
  const auto again = clients[0]->receive(1.0);
  ASSERT_TRUE(again);
  EXPECT_EQ(natnet::split(again->data(), again->size()).id, natnet::kServerInfo);
}

namespace {
// An independent reading of what the server sends, byte by byte from the published layouts
// (the SDK's NatNetTypes.h sSender_Server 3.0/4.x; the frame's section order of PacketClient.cpp
// and NatNetClient.py; the 4.1 section byte sizes and precision timestamp), not through
// natnet_protocol. Every read is bounds-checked; a short packet fails the test.
class Bytes {
 public:
  explicit Bytes(const std::vector<std::uint8_t>& b) : b_(b) {}
  template <class T>
  T get() {
    T v{};
    if (at_ + sizeof(T) > b_.size()) {
      ADD_FAILURE() << "read past the packet's " << b_.size() << " bytes at " << at_;
      return v;
    }
    std::memcpy(&v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string cstr() {
    std::string s;
    while (at_ < b_.size() && b_[at_] != 0) s.push_back(static_cast<char>(b_[at_++]));
    EXPECT_LT(at_, b_.size()) << "a string without its NUL";
    ++at_;
    return s;
  }
  void skip(std::size_t n) { at_ += n; }
  std::size_t at() const { return at_; }
  std::size_t size() const { return b_.size(); }

 private:
  const std::vector<std::uint8_t>& b_;
  std::size_t at_ = 0;
};

std::vector<std::uint8_t> raw_packet(std::uint16_t id, const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> p(4 + payload.size());
  const auto n = static_cast<std::uint16_t>(payload.size());
  std::memcpy(p.data(), &id, 2);
  std::memcpy(p.data() + 2, &n, 2);
  std::copy(payload.begin(), payload.end(), p.begin() + 4);
  return p;
}

// A datagram from `sock`: its message id, its payload (its stated length checked against the
// datagram) and where it came from.
struct Received {
  std::uint16_t id = 0;
  std::vector<std::uint8_t> payload;
  int from_port = 0;
};
Received receive_message(UdpSocket& sock) {
  Received r;
  Endpoint from;
  const auto d = sock.receive(2.0, &from);
  if (!d) {
    ADD_FAILURE() << "no datagram within 2 s";
    return r;
  }
  EXPECT_GE(d->size(), 4u);
  std::uint16_t n = 0;
  std::memcpy(&r.id, d->data(), 2);
  std::memcpy(&n, d->data() + 2, 2);
  EXPECT_EQ(d->size(), 4u + n) << "nBytes disagrees with the datagram";
  r.payload.assign(d->begin() + 4, d->end());
  r.from_port = from.port;
  return r;
}

// Checks one section header of a frame (4.1: the byte size that follows its count).
std::int32_t section(Bytes& b, bool sized, std::int32_t item_bytes) {
  const auto count = b.get<std::int32_t>();
  if (sized) {
    const auto bytes = b.get<std::int32_t>();
    if (item_bytes >= 0) {
      EXPECT_EQ(bytes, count * item_bytes);
    }
  }
  return count;
}

void check_conformance(const natnet::Version& v, bool multicast) {
  SCOPED_TRACE("NatNet " + v.str() + (multicast ? " multicast" : " unicast"));
  const bool v41 = v.major > 4 || (v.major == 4 && v.minor >= 1);
  TwoPens pens;
  sim::SimTracker& tracker = *pens.tracker;
  NatNetServerSettings ss;
  ss.command_port = free_udp_port();
  ss.data_port = free_udp_port();
  ss.multicast = multicast;
  ss.version = v;
  auto model = model_def(tracker.body_names());
  for (auto& rb : model.rigid_bodies)
    for (const auto& p : tracker.marker_layout(rb.name)) {
      natnet::RigidBodyMarkerDesc m;
      m.offset = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      m.name = rb.name + "_m";
      rb.markers.push_back(m);
    }
  NatNetServer server(ss, model);
  UdpSocket client("127.0.0.1", 0);
  std::unique_ptr<UdpSocket> group;
  if (multicast) {
    group = std::make_unique<UdpSocket>("0.0.0.0", ss.data_port, true);
    group->join_multicast(natnet::kMulticastGroup, "127.0.0.1");
  }
  const Endpoint to = endpoint("127.0.0.1", ss.command_port);

  // CONNECT: "Ping", padding to 270 bytes, the version asked for at bytes 265..268.
  std::vector<std::uint8_t> ping(270, 0);
  std::memcpy(ping.data(), "Ping", 4);
  ping[265] = v.major;
  ping[266] = v.minor;
  client.send_to(to, raw_packet(natnet::kConnect, ping));
  server.poll(1.0);
  const Received info = receive_message(client);
  EXPECT_EQ(info.id, 1);
  EXPECT_EQ(info.from_port, ss.command_port);
  ASSERT_EQ(info.payload.size(), 256u + 4 + 4 + 8 + 2 + 1 + 4);
  Bytes si(info.payload);
  EXPECT_EQ(si.cstr(), "tracetwin NatNet emulator");
  si.skip(256 - si.at() + 4);  // the rest of szName, then the app version
  EXPECT_EQ(si.get<std::uint8_t>(), v.major);
  EXPECT_EQ(si.get<std::uint8_t>(), v.minor);
  si.skip(2);
  EXPECT_EQ(si.get<std::uint64_t>(), 1000000000ull);  // ticks per second
  EXPECT_EQ(si.get<std::uint16_t>(), ss.data_port);
  EXPECT_EQ(si.get<std::uint8_t>(), multicast ? 1 : 0);
  const std::array<std::uint8_t, 4> want_group =
      multicast ? std::array<std::uint8_t, 4>{239, 255, 42, 99} : std::array<std::uint8_t, 4>{};
  for (auto g : want_group) EXPECT_EQ(si.get<std::uint8_t>(), g);

  // MODELDEF: each rigid body with its markers (offsets, active labels, names from 4.0).
  client.send_to(to, raw_packet(natnet::kRequestModelDef, {}));
  server.poll(1.0);
  const Received md = receive_message(client);
  EXPECT_EQ(md.id, 5);
  Bytes m(md.payload);
  ASSERT_EQ(m.get<std::int32_t>(), 2);
  for (const std::string name : {"pen", "sympen"}) {
    EXPECT_EQ(m.get<std::int32_t>(), 1);  // a rigid body description
    std::size_t start = 0;
    std::int32_t bytes = -1;
    if (v41) {
      bytes = m.get<std::int32_t>();
      start = m.at();
    }
    EXPECT_EQ(m.cstr(), name);
    m.get<std::int32_t>();                 // id
    EXPECT_EQ(m.get<std::int32_t>(), -1);  // parent
    m.skip(12);                            // offset
    const auto n = m.get<std::int32_t>();
    EXPECT_EQ(static_cast<std::size_t>(n), tracker.marker_layout(name).size());
    const auto layout = tracker.marker_layout(name);
    for (std::int32_t k = 0; k < n; ++k) {
      EXPECT_FLOAT_EQ(m.get<float>(), static_cast<float>(layout[k].x()));
      EXPECT_FLOAT_EQ(m.get<float>(), static_cast<float>(layout[k].y()));
      EXPECT_FLOAT_EQ(m.get<float>(), static_cast<float>(layout[k].z()));
    }
    for (std::int32_t k = 0; k < n; ++k) EXPECT_EQ(m.get<std::int32_t>(), 0);  // passive
    if (v.major >= 4) {
      for (std::int32_t k = 0; k < n; ++k) EXPECT_EQ(m.cstr(), name + "_m");
    }
    if (v41) {
      EXPECT_EQ(m.at() - start, static_cast<std::size_t>(bytes));
    }
  }
  EXPECT_EQ(m.at(), m.size());

  // Clock sync: the stamp echoed, then the server's clock.
  std::vector<std::uint8_t> stamp(8);
  const std::uint64_t token = 0x1122334455667788ull;
  std::memcpy(stamp.data(), &token, 8);
  client.send_to(to, raw_packet(natnet::kEchoRequest, stamp));
  server.poll(1.0);
  const Received echo = receive_message(client);
  EXPECT_EQ(echo.id, 13);
  ASSERT_EQ(echo.payload.size(), 16u);
  Bytes e(echo.payload);
  EXPECT_EQ(e.get<std::uint64_t>(), token);
  EXPECT_GT(e.get<std::uint64_t>(), 0u);

  // FrameRate: a float32, as the SDK's sample reads it.
  std::vector<std::uint8_t> cmd{'F', 'r', 'a', 'm', 'e', 'R', 'a', 't', 'e', 0};
  client.send_to(to, raw_packet(natnet::kRequest, cmd));
  server.poll(1.0);
  const Received rate = receive_message(client);
  EXPECT_EQ(rate.id, 3);
  ASSERT_EQ(rate.payload.size(), 4u);
  EXPECT_FLOAT_EQ(Bytes(rate.payload).get<float>(), 120.0f);

  // Two frames: every section in order, the clock stamps advancing, nothing after the end.
  std::uint64_t last_transmit = 0;
  for (int k = 0; k < 2; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    server.publish(to_natnet(tracker.next_frame()));
    const Received fr = receive_message(multicast ? *group : client);
    EXPECT_EQ(fr.id, 7);
    if (!multicast) {
      EXPECT_EQ(fr.from_port, ss.data_port);
    }
    Bytes f(fr.payload);
    f.get<std::int32_t>();              // frame number
    EXPECT_EQ(section(f, v41, -1), 0);  // marker sets
    EXPECT_EQ(section(f, v41, 12), 0);  // legacy markers
    const auto bodies = section(f, v41, 38);
    EXPECT_EQ(bodies, 2);
    for (std::int32_t b = 0; b < bodies; ++b) {
      EXPECT_EQ(f.get<std::int32_t>(), b + 1);
      f.skip(4 * 3 + 4 * 4 + 4);  // position, orientation, mean marker error
      f.get<std::int16_t>();      // params
    }
    EXPECT_EQ(section(f, v41, -1), 0);  // skeletons
    if (v41) {
      EXPECT_EQ(section(f, true, -1), 0);  // assets (4.1)
    }
    const auto labeled = section(f, v41, 26);
    f.skip(static_cast<std::size_t>(labeled) * 26);
    EXPECT_EQ(section(f, v41, -1), 0);  // force plates
    EXPECT_EQ(section(f, v41, -1), 0);  // devices
    f.get<std::uint32_t>();             // timecode
    f.get<std::uint32_t>();             // timecode subframe
    f.get<double>();                    // timestamp
    const auto mid = f.get<std::uint64_t>(), received = f.get<std::uint64_t>(),
               transmit = f.get<std::uint64_t>();
    EXPECT_GT(mid, 0u);
    EXPECT_LE(mid, received);
    EXPECT_LE(received, transmit);
    EXPECT_GT(transmit, last_transmit);
    last_transmit = transmit;
    if (v41) f.skip(8);                   // precision timestamp: seconds, fraction (4.1 and later)
    f.get<std::int16_t>();                // params
    EXPECT_EQ(f.get<std::int32_t>(), 0);  // end of data
    EXPECT_EQ(f.at(), f.size()) << "bytes after the frame's end";
  }
}
}  // namespace

TEST(NatNetServer, ConformsToThePublishedLayouts) {
  for (const auto& v : {kV30, kV40, kV41})
    for (bool multicast : {false, true}) check_conformance(v, multicast);
}
