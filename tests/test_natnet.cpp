// NatNet: the packet codec (3.x, 4.0, 4.1), bad packets, and the driver against the server
// end over loopback, fed by the simulated tracker (REFERENCE.md §5).
#include <gtest/gtest.h>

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
struct Loopback {
  std::shared_ptr<sim::World> world;
  std::unique_ptr<sim::SimTracker> tracker;
  std::unique_ptr<NatNetServer> server;
  std::vector<hal::TrackerFrame> sent;
  std::atomic<bool> stop{false};
  std::thread thread;

  Loopback(const natnet::Version& v, bool left_handed) {
    sim::WorldConfig c;
    c.cell_model = std::string(TRACETWIN_TEST_DATA) + "/tracker_scene.xml";
    world = std::make_shared<sim::World>(c);
    sim::TrackerSettings ts;
    ts.bodies = {{"pen", "pen", "pen_m"}, {"sympen", "sympen", "sympen_m"}};
    tracker = std::make_unique<sim::SimTracker>(world, ts);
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
  sim::WorldConfig c;
  c.cell_model = std::string(TRACETWIN_TEST_DATA) + "/tracker_scene.xml";
  auto world = std::make_shared<sim::World>(c);
  sim::TrackerSettings ts;
  ts.bodies = {{"pen", "pen", "pen_m"}, {"sympen", "sympen", "sympen_m"}};
  sim::SimTracker tracker(world, ts);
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
  raw.send_to(server, natnet::pack(natnet::kRequest, natnet::encode_string(std::string(40000, 'x'))));
  EXPECT_NO_THROW(l.server->poll(0.5));
  EXPECT_EQ(l.server->rejected(), 1u);
  raw.send_to(server, natnet::pack(natnet::kRequest, natnet::encode_string("FrameRate")));
  l.server->poll(0.5);
  const auto d = raw.receive(1.0);
  ASSERT_TRUE(d);
  EXPECT_EQ(natnet::split(d->data(), d->size()).id, natnet::kResponse);
}
