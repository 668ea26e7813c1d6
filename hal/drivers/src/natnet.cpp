#include "tracetwin/drivers/natnet.hpp"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace tracetwin::drivers {

namespace {
double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

natnet::Version parse_version(hal::ConfigSection& s, const char* key, const natnet::Version& def) {
  const std::string t = s.text(key, std::to_string(def.major) + "." + std::to_string(def.minor));
  int a = -1, b = -1;
  char dot = 0;
  std::istringstream in(t);
  if (!(in >> a >> dot >> b) || dot != '.' || a < 0 || a > 255 || b < 0 || b > 255) {
    s.error(key, "expected a NatNet version MAJOR.MINOR such as 4.1, got '" + t + "'");
    return def;
  }
  natnet::Version v{static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b), 0, 0};
  if (!natnet::supported(v)) s.error(key, "NatNet " + t + " is not supported: expected 3.x or 4.x");
  return v;
}
}  // namespace

NatNetSettings load_natnet_settings(hal::ConfigSection s) {
  NatNetSettings n;
  n.server = s.text("server", n.server);
  n.local = s.text("local", n.local);
  n.command_port = static_cast<int>(s.integer("command_port", n.command_port, 1, 65535));
  n.data_port = static_cast<int>(s.integer("data_port", n.data_port, 1, 65535));
  n.multicast = s.boolean("multicast", n.multicast);
  n.multicast_group = s.text("multicast_group", n.multicast_group);
  n.request = parse_version(s, "request_version", n.request);
  n.rate_hz = s.number("rate_hz", n.rate_hz, 1.0, 1000.0);
  n.timeout_s = s.number("timeout_s", n.timeout_s, 0.01, 600.0);
  n.keepalive_s = s.number("keepalive_s", n.keepalive_s, 0.01, 60.0);
  n.max_backlog_s = s.number("max_backlog_s", n.max_backlog_s, 0.0, 60.0);
  n.volume_radius_m = 1e-3 * s.number("volume_radius_mm", 1e3 * n.volume_radius_m, 100.0, 1e6);
  n.left_handed = s.boolean("left_handed", n.left_handed);
  if (s.has("bodies")) {
    n.bodies.clear();
    for (auto b : s.sections("bodies")) {
      NatNetBody body;
      body.name = b.required_text("name");
      body.asset = b.text("asset", body.name);
      b.finish();
      n.bodies.push_back(body);
    }
    if (n.bodies.empty()) s.error("bodies", "expected at least one rigid body");
  }
  s.finish();
  return n;
}

natnet::FrameOfData to_natnet(const hal::TrackerFrame& f) {
  natnet::FrameOfData out;
  out.frame_number = static_cast<std::int32_t>(f.frame_number);
  out.timestamp = f.time_s;
  out.params = f.recording ? 0x01 : 0x00;
  for (std::size_t k = 0; k < f.bodies.size(); ++k) {
    const auto& b = f.bodies[k];
    natnet::RigidBody rb;
    rb.id = static_cast<std::int32_t>(k + 1);
    if (b.valid) {
      const Eigen::Vector3d p = b.pose.translation();
      const Eigen::Quaterniond q(b.pose.linear());
      rb.position = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                     static_cast<float>(p.z())};
      rb.quat = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                 static_cast<float>(q.w())};
      rb.mean_error = static_cast<float>(b.mean_marker_error_m);
      rb.params = 0x01;
    }
    out.rigid_bodies.push_back(rb);
  }
  return out;
}

natnet::ModelDef model_def(const std::vector<std::string>& names) {
  natnet::ModelDef m;
  for (std::size_t k = 0; k < names.size(); ++k) {
    natnet::RigidBodyDescription d;
    d.name = names[k];
    d.id = static_cast<std::int32_t>(k + 1);
    m.rigid_bodies.push_back(d);
  }
  return m;
}

void mirror_z(natnet::RigidBody& b) {
  b.position[2] = -b.position[2];
  b.quat[2] = -b.quat[2];
  b.quat[3] = -b.quat[3];
}

// ---------------------------------------------------------------- client

NatNetTracker::NatNetTracker(const NatNetSettings& settings) : settings_(settings) {
  const std::string who =
      "natnet: server " + settings_.server + ":" + std::to_string(settings_.command_port);
  server_ = endpoint(settings_.server, settings_.command_port);
  command_ = std::make_unique<UdpSocket>(settings_.local, 0);
  if (settings_.multicast) {
    data_ = std::make_unique<UdpSocket>("0.0.0.0", settings_.data_port, true);
    data_->join_multicast(settings_.multicast_group, settings_.local);
  }
  // CONNECT → SERVERINFO, a few tries (UDP may drop the first).
  bool have_info = false;
  for (int attempt = 0; attempt < 3 && !have_info; ++attempt) {
    command_->send_to(server_,
                      natnet::pack(natnet::kConnect, natnet::encode_connect(settings_.request)));
    const double until = wall_now() + std::max(0.5, settings_.timeout_s / 3.0);
    while (wall_now() < until) {
      auto m = receive(*command_, until - wall_now());
      if (m && m->id == natnet::kServerInfo) {
        info_ = natnet::decode_server_info(m->payload);
        have_info = true;
        break;
      }
    }
  }
  if (!have_info)
    throw std::runtime_error(who +
                             ": no SERVERINFO answer to CONNECT (is Motive streaming, and "
                             "unicast/multicast as configured?)");
  if (!natnet::supported(info_.natnet)) {
    throw std::runtime_error(who + " ('" + info_.application + "') streams NatNet " +
                             info_.natnet.str() + "; this driver reads 3.x and 4.x");
  }
  // REQUEST_MODELDEF → MODELDEF.
  std::optional<natnet::ModelDef> model;
  for (int attempt = 0; attempt < 3 && !model; ++attempt) {
    command_->send_to(server_, natnet::pack(natnet::kRequestModelDef, {}));
    const double until = wall_now() + std::max(0.5, settings_.timeout_s / 3.0);
    while (wall_now() < until) {
      auto m = receive(*command_, until - wall_now());
      if (m && m->id == natnet::kModelDef) {
        model = natnet::decode_model_def(m->payload, info_.natnet);
        break;
      }
    }
  }
  if (!model) throw std::runtime_error(who + ": no MODELDEF answer to REQUEST_MODELDEF");
  std::string streamed;
  for (const auto& rb : model->rigid_bodies) streamed += (streamed.empty() ? "" : ", ") + rb.name;
  for (const auto& b : settings_.bodies) {
    int id = -1;
    for (const auto& rb : model->rigid_bodies)
      if (rb.name == b.asset) id = rb.id;
    if (id < 0) {
      throw std::runtime_error(who + ": Motive streams no rigid body named '" + b.asset +
                               "' (for '" + b.name +
                               "'); it streams: " + (streamed.empty() ? "none" : streamed));
    }
    ids_[b.name] = id;
  }
  last_call_ = wall_now();
  thread_ = std::thread([this] { receiver(); });
}

NatNetTracker::~NatNetTracker() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  try {
    if (command_) command_->send_to(server_, natnet::pack(natnet::kDisconnect, {}));
  } catch (...) {  // the server may be gone; nothing to report from a destructor
  }
}

std::vector<std::string> NatNetTracker::body_names() const {
  std::vector<std::string> out;
  for (const auto& b : settings_.bodies) out.push_back(b.name);
  return out;
}

hal::TrackerFrame NatNetTracker::convert(const natnet::FrameOfData& raw) const {
  hal::TrackerFrame f;
  f.frame_number = static_cast<std::uint64_t>(raw.frame_number);
  f.time_s = raw.timestamp;
  f.recording = raw.recording();
  for (const auto& b : settings_.bodies) {
    hal::RigidBodySample smp;
    smp.name = b.name;
    smp.id = ids_.at(b.name);
    smp.time_s = f.time_s;
    for (natnet::RigidBody rb : raw.rigid_bodies) {
      if (rb.id != smp.id) continue;
      if (settings_.left_handed) mirror_z(rb);
      if (!rb.tracking_valid()) break;  // the pose is meaningless without the valid bit
      const Eigen::Quaterniond q(rb.quat[3], rb.quat[0], rb.quat[1], rb.quat[2]);
      if (!(q.norm() > 0.5)) break;
      const Eigen::Vector3d p(rb.position[0], rb.position[1], rb.position[2]);
      // A pose no tracked body can have (NaN, 1e39 m) is a fault, not a measurement.
      if (!p.allFinite() || !q.coeffs().allFinite() || !(p.norm() <= settings_.volume_radius_m)) {
        ++implausible_;
        break;
      }
      smp.pose.linear() = q.normalized().toRotationMatrix();
      smp.pose.translation() = p;
      smp.valid = true;
      smp.mean_marker_error_m = rb.mean_error;
      break;
    }
    f.bodies.push_back(smp);
  }
  return f;
}

void NatNetTracker::receiver() {
  double last_keepalive = wall_now();
  while (!stop_) {
    if (!settings_.multicast && wall_now() - last_keepalive >= settings_.keepalive_s) {
      try {
        command_->send_to(server_, natnet::pack(natnet::kKeepAlive, {}));
      } catch (const NetError&) {  // the server is gone: next_frame() times out and says so
      }
      last_keepalive = wall_now();
    }
    for (UdpSocket* s : {command_.get(), data_.get()}) {
      if (!s) continue;
      auto msg = receive(*s, settings_.multicast ? 0.01 : 0.02);
      if (!msg) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      if (msg->id == natnet::kFrameOfData) {
        try {
          queue_.push_back(natnet::decode_frame(msg->payload, info_.natnet));
          ++stats_.frames;
          if (queue_.size() > 100000) {  // nobody reads: keep memory bounded
            queue_.pop_front();
            ++stats_.skipped;
          }
        } catch (const natnet::DecodeError& e) {
          ++stats_.rejected;
          stats_.last_error = e.what();
        }
      } else if (msg->id == natnet::kResponse || msg->id == natnet::kUnrecognizedRequest) {
        responses_.emplace_back(msg->id, natnet::decode_string(msg->payload));
      } else {
        ++stats_.other;
      }
      arrived_.notify_all();
    }
  }
}

std::optional<natnet::Message> NatNetTracker::receive(UdpSocket& s, double timeout_s) {
  auto d = s.receive(timeout_s);
  if (!d) return std::nullopt;
  try {
    return natnet::split(d->data(), d->size());
  } catch (const natnet::DecodeError& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.rejected;
    stats_.last_error = e.what();
    return std::nullopt;
  }
}

NatNetStats NatNetTracker::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  NatNetStats s = stats_;
  s.implausible = implausible_;
  return s;
}

hal::TrackerFrame NatNetTracker::next_frame() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (wall_now() - last_call_ > settings_.max_backlog_s && !queue_.empty()) {
    stats_.skipped += queue_.size();  // stale: the caller was busy elsewhere
    queue_.clear();
  }
  const bool got = arrived_.wait_for(lock, std::chrono::duration<double>(settings_.timeout_s),
                                     [&] { return !queue_.empty(); });
  if (!got) {
    std::ostringstream m;
    m << "natnet: no frame of data from " << settings_.server << " for " << settings_.timeout_s
      << " s (" << stats_.frames << " frames so far, " << stats_.rejected << " packets rejected"
      << (stats_.last_error.empty() ? "" : ", last: " + stats_.last_error) << ")";
    throw std::runtime_error(m.str());
  }
  last_ = queue_.front();
  queue_.pop_front();
  last_call_ = wall_now();
  lock.unlock();
  return convert(last_);
}

hal::RigidBodySample NatNetTracker::measure(const std::string& body, double duration_s) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.skipped += queue_.size();
    queue_.clear();
    last_call_ = wall_now();
  }
  return hal::Tracker::measure(body, duration_s);
}

void NatNetTracker::take_command(const std::string& text) {
  const std::string r = command(text);
  if (r.rfind("Unrecognized", 0) == 0 || r.rfind("Error", 0) == 0)
    throw std::runtime_error("natnet: " + text + " refused by the server: " + r);
}
void NatNetTracker::start_recording() {
  take_command("StartRecording");
}
void NatNetTracker::stop_recording() {
  take_command("StopRecording");
}

std::string NatNetTracker::command(const std::string& text) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    responses_.clear();
  }
  command_->send_to(server_, natnet::pack(natnet::kRequest, natnet::encode_string(text)));
  std::unique_lock<std::mutex> lock(mutex_);
  if (!arrived_.wait_for(lock, std::chrono::duration<double>(settings_.timeout_s),
                         [&] { return !responses_.empty(); })) {
    throw std::runtime_error("natnet: no RESPONSE to the command '" + text + "' within " +
                             std::to_string(settings_.timeout_s) + " s");
  }
  const auto [id, body] = responses_.front();
  responses_.pop_front();
  if (id == natnet::kUnrecognizedRequest)
    throw std::runtime_error("natnet: the server did not recognise the command '" + text + "'");
  return body;
}

// ---------------------------------------------------------------- server

NatNetServer::NatNetServer(const NatNetServerSettings& settings, natnet::ModelDef model)
    : settings_(settings), model_(std::move(model)) {
  command_ = std::make_unique<UdpSocket>(settings_.bind, settings_.command_port);
  if (settings_.multicast) {
    command_->multicast_out(settings_.bind, true);
  } else {
    // Motive sends unicast frames from its data port; NaturalPoint's client library drops
    // frames from any other source port.
    data_ = std::make_unique<UdpSocket>(settings_.bind, settings_.data_port);
  }
}

// The high-resolution clock the frames' stamps and the clock sync use: nanoseconds since the
// server started (frequency 1e9 in SERVERINFO).
std::uint64_t NatNetServer::ticks() const {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now() - started_)
                                        .count());
}

int NatNetServer::data_port() const {
  return data_ ? data_->local_port() : settings_.data_port;
}

void NatNetServer::poll(double timeout_s) {
  double wait = timeout_s;
  for (;;) {
    Endpoint from;
    auto d = command_->receive(wait, &from);
    if (!d) return;
    wait = 0.0;
    natnet::Message m;
    try {
      m = natnet::split(d->data(), d->size(), /*allow_trailing=*/true);
    } catch (const natnet::DecodeError&) {
      ++rejected_;
      continue;
    }
    // A reply that cannot be sent (too large, the peer gone) is that request's failure, not
    // the server's: it is counted and the server goes on.
    auto reply = [&](std::uint16_t id, const std::vector<std::uint8_t>& p) {
      try {
        command_->send_to(from, natnet::pack(id, p));
      } catch (const std::exception&) {
        ++rejected_;
      }
    };
    switch (m.id) {
      case natnet::kConnect: {
        if (!settings_.multicast && !clients_.count(from) &&
            clients_.size() >= settings_.max_clients) {
          reply(natnet::kMessageString,
                natnet::encode_string("this server takes at most " +
                                      std::to_string(settings_.max_clients) +
                                      " unicast clients; try again when one has left"));
          ++rejected_;
          break;
        }
        natnet::ServerInfo info;
        info.application = settings_.application;
        info.app_version = {3, 1, 0, 0};
        info.natnet = settings_.version;
        info.clock_frequency = 1000000000ull;
        info.data_port = static_cast<std::uint16_t>(data_port());
        info.multicast = settings_.multicast;
        if (settings_.multicast) {
          unsigned a = 0, b = 0, c = 0, d = 0;
          if (std::sscanf(settings_.multicast_group.c_str(), "%u.%u.%u.%u", &a, &b, &c, &d) == 4)
            info.multicast_group = {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b),
                                    static_cast<std::uint8_t>(c), static_cast<std::uint8_t>(d)};
        }
        reply(natnet::kServerInfo, natnet::encode_server_info(info));
        if (!settings_.multicast) clients_[from] = wall_now();
        if (on_connect) on_connect();
        break;
      }
      case natnet::kEchoRequest: {
        if (m.payload.size() < 8) {
          reply(natnet::kUnrecognizedRequest, {});
          break;
        }
        std::uint64_t stamp = 0;
        std::memcpy(&stamp, m.payload.data(), 8);
        reply(natnet::kEchoResponse, natnet::encode_echo_response(stamp, ticks()));
        break;
      }
      case natnet::kRequestModelDef:
        reply(natnet::kModelDef, natnet::encode_model_def(model_, settings_.version));
        break;
      case natnet::kRequestFrameOfData:
        reply(natnet::kFrameOfData, natnet::encode_frame(latest_, settings_.version));
        break;
      case natnet::kKeepAlive:
        if (clients_.count(from)) clients_[from] = wall_now();
        break;
      case natnet::kDisconnect:
        clients_.erase(from);
        break;
      case natnet::kRequest: {
        const std::string cmd = natnet::decode_string(m.payload);
        if (cmd == "FrameRate") {  // the SDK's sample reads the reply as one float32
          const float rate = static_cast<float>(settings_.frame_rate_hz);
          std::vector<std::uint8_t> p(4);
          std::memcpy(p.data(), &rate, 4);
          reply(natnet::kResponse, p);
        } else if (on_command) {
          reply(natnet::kResponse, natnet::encode_string(on_command(cmd)));
        } else {
          reply(natnet::kUnrecognizedRequest, {});
        }
        break;
      }
      default:
        reply(natnet::kUnrecognizedRequest, {});
    }
  }
}

void NatNetServer::publish(natnet::FrameOfData frame) {
  const double now_s = wall_now();
  if (settings_.left_handed)
    for (auto& b : frame.rigid_bodies) mirror_z(b);
  // The twin computes a frame when it publishes it: exposure, arrival and transmission at once.
  const std::uint64_t now_ticks = ticks();
  if (frame.stamp_mid_exposure == 0) frame.stamp_mid_exposure = now_ticks;
  if (frame.stamp_data_received == 0) frame.stamp_data_received = now_ticks;
  if (frame.stamp_transmit == 0) frame.stamp_transmit = now_ticks;
  latest_ = frame;
  const auto bytes =
      natnet::pack(natnet::kFrameOfData, natnet::encode_frame(frame, settings_.version));
  for (auto it = clients_.begin(); it != clients_.end();) {
    if (now_s - it->second > settings_.client_timeout_s) {
      it = clients_.erase(it);
      continue;
    }
    try {
      data_->send_to(it->first, bytes);
      ++it;
    } catch (const std::exception&) {  // that client's failure (gone, unreachable), not ours
      it = clients_.erase(it);
      ++rejected_;
    }
  }
  if (settings_.multicast) {
    try {
      command_->send_to(endpoint(settings_.multicast_group, settings_.data_port), bytes);
    } catch (const std::exception&) {  // no route for the group now: this frame is lost
      ++rejected_;
    }
  }
}

}  // namespace tracetwin::drivers
