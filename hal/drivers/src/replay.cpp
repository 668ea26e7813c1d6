#include "tracetwin/drivers/replay.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <zlib.h>

namespace tracetwin::drivers {

namespace {
// 04: checksummed blocks, each call's place in the order of calls and its arguments.
constexpr char kMagic[8] = {'T', 'T', 'R', 'E', 'C', '0', '4', '\n'};
// The largest event (a depth frame of 4096 x 4096 at float + u16 + u8 is 112 MiB).
constexpr std::uint32_t kMaxBlock = 1u << 28;

// Event kinds, one per device call.
enum Kind : std::uint8_t {
  kHeader = 0,
  kFrame = 1,
  kMeasure,
  kStartRecording,
  kTeachDone,
  kBodyNames,
  kRate,
  kIntrinsics = 20,
  kCapture,
  kConnect = 40,
  kDisconnect,
  kSetServo,
  kServoOn,
  kJointNames,
  kLower,
  kUpper,
  kJointState,
  kFlangePose,
  kForward,
  kInverse,
  kStartTool,
  kStartJoint,
  kMotionDone,
  kWaitDone,
  kMaxSpeed,
};
// What a device reports once, when it is made: outside the order of calls.
bool is_static(std::uint8_t k) {
  return k == kHeader || k == kBodyNames || k == kRate || k == kIntrinsics || k == kJointNames ||
         k == kLower || k == kUpper || k == kMaxSpeed;
}
constexpr std::uint64_t kUnordered = ~std::uint64_t{0};

const char* kind_name(std::uint8_t k) {
  switch (k) {
    case kHeader:
      return "the file header";
    case kFrame:
      return "next_frame";
    case kMeasure:
      return "measure";
    case kStartRecording:
      return "start_recording";
    case kTeachDone:
      return "demonstration_done";
    case kBodyNames:
      return "body_names";
    case kRate:
      return "rate_hz";
    case kIntrinsics:
      return "intrinsics";
    case kCapture:
      return "capture";
    case kConnect:
      return "connect";
    case kDisconnect:
      return "disconnect";
    case kSetServo:
      return "set_servo";
    case kServoOn:
      return "servo_on";
    case kJointNames:
      return "joint_names";
    case kLower:
      return "lower_limits";
    case kUpper:
      return "upper_limits";
    case kJointState:
      return "joint_state";
    case kFlangePose:
      return "flange_pose";
    case kForward:
      return "forward_kinematics";
    case kInverse:
      return "inverse_kinematics";
    case kStartTool:
      return "start (tool poses)";
    case kStartJoint:
      return "start (joints)";
    case kMotionDone:
      return "motion_done";
    case kWaitDone:
      return "wait_motion_done";
    case kMaxSpeed:
      return "max_speed";
    default:
      return "unknown";
  }
}

// File layout (format 4): the magic, then blocks. A block is one event: kind (u8), ok (u8),
// payload length (u32), the payload, and a CRC-32 (zlib) of all that. A payload begins with
// the call's place among every device's calls of the run (u64, CallOrder; kUnordered for what
// a device reports when it is made), then the call's arguments, then its result (ok) or its
// failure (not ok: end of stream u8, message). The first block (kHeader) carries the
// recording's id, shared by every file of one recording. Integers and doubles are
// little-endian as the machine writes them.
class Out {
 public:
  Out(const std::string& file, const std::string& recording_id, std::shared_ptr<CallOrder> order)
      : file_(file),
        f_(file, std::ios::binary | std::ios::trunc),
        order_(order ? std::move(order) : std::make_shared<CallOrder>()) {
    if (!f_) throw std::runtime_error("record: cannot create " + file + ": " + std::strerror(errno));
    f_.write(kMagic, sizeof kMagic);
    begin(kHeader);
    str(recording_id);
  }
  ~Out() {
    try {
      flush();
    } catch (...) {  // a destructor cannot report; the next read of the file will
    }
  }
  Out(const Out&) = delete;
  Out& operator=(const Out&) = delete;
  template <class T>
  void put(T v) {
    block_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void str(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    block_.append(s);
  }
  void strings(const std::vector<std::string>& v) {
    put<std::uint32_t>(static_cast<std::uint32_t>(v.size()));
    for (const auto& s : v) str(s);
  }
  void vec(const Eigen::VectorXd& v) {
    put<std::uint32_t>(static_cast<std::uint32_t>(v.size()));
    for (Eigen::Index i = 0; i < v.size(); ++i) put<double>(v[i]);
  }
  void pose(const Eigen::Isometry3d& T) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put<double>(T.matrix()(r, c));
  }
  template <class T>
  void array(const std::vector<T>& a) {
    put<std::uint64_t>(a.size());
    if (!a.empty()) block_.append(reinterpret_cast<const char*>(a.data()), a.size() * sizeof(T));
  }
  /// An event: kind, ok (0: the call threw, followed by the message) and the call's place in
  /// the order of calls. Ends the last one.
  void begin(std::uint8_t kind, bool ok = true) {
    end_block();
    kind_ = kind;
    ok_ = ok ? 1 : 0;
    open_ = true;
    put<std::uint64_t>(is_static(kind) ? kUnordered : order_->next++);
  }
  /// A failed call: `args` writes its arguments.
  template <class Args>
  void failed(std::uint8_t kind, Args&& args, const std::exception& e, bool end_of_stream) {
    begin(kind, false);
    args();
    put<std::uint8_t>(end_of_stream ? 1 : 0);
    str(e.what());
    flush();
  }
  void flush() {
    end_block();
    f_.flush();
    if (!f_) throw std::runtime_error("record: cannot write " + file_ + ": " + std::strerror(errno));
  }

 private:
  void end_block() {
    if (!open_) return;
    if (block_.size() > kMaxBlock)
      throw std::runtime_error("record: an event of " + std::to_string(block_.size()) +
                               " bytes is larger than a block may be (" + file_ + ")");
    std::string head(6, '\0');
    head[0] = static_cast<char>(kind_);
    head[1] = static_cast<char>(ok_);
    const auto n = static_cast<std::uint32_t>(block_.size());
    std::memcpy(head.data() + 2, &n, sizeof n);
    uLong crc = crc32(0L, Z_NULL, 0);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(head.data()), 6);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(block_.data()), static_cast<uInt>(n));
    const auto c = static_cast<std::uint32_t>(crc);
    f_.write(head.data(), 6);
    f_.write(block_.data(), static_cast<std::streamsize>(n));
    f_.write(reinterpret_cast<const char*>(&c), sizeof c);
    block_.clear();
    open_ = false;
  }

  std::string file_;
  std::ofstream f_;
  std::string block_;
  std::uint8_t kind_ = 0, ok_ = 1;
  bool open_ = false;
  std::shared_ptr<CallOrder> order_;
};

class In {
 public:
  /// expected_id: the recording the file must belong to (empty: any).
  In(const std::string& file, const std::string& expected_id, std::shared_ptr<CallOrder> order)
      : file_(file), f_(file, std::ios::binary), order_(std::move(order)) {
    std::error_code ec;
    size_ = std::filesystem::file_size(file, ec);
    char m[sizeof kMagic] = {};
    if (!f_ || ec) throw std::runtime_error("replay: cannot read " + file);
    if (!f_.read(m, sizeof m) || std::memcmp(m, kMagic, sizeof m) != 0) {
      const bool older = std::memcmp(m, "TTREC", 5) == 0;
      throw std::runtime_error("replay: " + file + " is not a tracetwin recording of format 4" +
                               (older ? " (an older format: record the run again)" : ""));
    }
    offset_ = sizeof m;
    expect(kHeader);
    id_ = str();
    if (!expected_id.empty() && id_ != expected_id)
      throw std::runtime_error("replay: " + file + " belongs to recording " + id_ +
                               ", not to the folder's recording " + expected_id +
                               " (files from different recordings)");
  }
  template <class T>
  T get() {
    T v;
    need(sizeof v, "a value");
    std::memcpy(&v, block_.data() + pos_, sizeof v);
    pos_ += sizeof v;
    return v;
  }
  std::string str() {
    const auto n = get<std::uint32_t>();
    need(n, "a text");
    std::string s(block_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  std::vector<std::string> strings() {
    const auto n = get<std::uint32_t>();
    need(std::size_t{n} * 4, "a list of texts");
    std::vector<std::string> v(n);
    for (auto& s : v) s = str();
    return v;
  }
  Eigen::VectorXd vec() {
    const auto n = get<std::uint32_t>();
    need(std::size_t{n} * sizeof(double), "a vector");
    Eigen::VectorXd v(n);
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = get<double>();
    return v;
  }
  Eigen::Isometry3d pose() {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = get<double>();
    return T;
  }
  template <class T>
  std::vector<T> array() {
    const auto n = get<std::uint64_t>();
    if (n > (block_.size() - pos_) / sizeof(T))
      damaged("an array of " + std::to_string(n) + " elements is longer than its event");
    std::vector<T> a(n);
    if (n > 0) std::memcpy(a.data(), block_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return a;
  }
  bool at_end() const { return offset_ >= size_; }
  /// What is left after the last event the run asked for ("" when nothing).
  std::string unread() const {
    if (at_end()) return "";
    return file_ + " has " + std::to_string(size_ - offset_) + " bytes from offset " +
           std::to_string(offset_) + " that the replayed run did not ask for (appended, or " +
           "another run's)";
  }
  const std::string& id() const { return id_; }
  /// The next event must be `kind` (the call being replayed), at its place in the order of
  /// calls; then rethrows a recorded failure. A call with arguments: `with_arguments`, compare
  /// them (same()), then outcome().
  void expect(std::uint8_t kind, bool with_arguments = false) {
    if (pos_ != block_.size())
      damaged(std::to_string(block_.size() - pos_) + " bytes of the event were not read");
    if (at_end()) {
      throw hal::ReplayDiverged(std::string("replay: the pipeline called ") + kind_name(kind) +
                                " after the end of " + file_ + " (" + std::to_string(events_) +
                                " events): the replay asks for more than the run did");
    }
    block_offset_ = offset_;
    ++events_;
    char head[6];
    if (size_ - offset_ < 10 || !f_.read(head, sizeof head)) truncated("its block header");
    std::uint32_t n = 0;
    std::memcpy(&n, head + 2, sizeof n);
    if (n > kMaxBlock || n > size_ - offset_ - 10)
      truncated("a block of " + std::to_string(n) + " bytes");
    block_.resize(n);
    std::uint32_t stored = 0;
    if (!f_.read(block_.data(), static_cast<std::streamsize>(n)) ||
        !f_.read(reinterpret_cast<char*>(&stored), sizeof stored))
      truncated("its block");
    uLong crc = crc32(0L, Z_NULL, 0);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(head), 6);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(block_.data()), static_cast<uInt>(n));
    if (static_cast<std::uint32_t>(crc) != stored) damaged("checksum mismatch");
    offset_ += 10 + std::uint64_t{n};
    pos_ = 0;
    const auto k = static_cast<std::uint8_t>(head[0]);
    const auto ok = static_cast<std::uint8_t>(head[1]);
    if (k != kind) {
      throw hal::ReplayDiverged(std::string("replay: event ") + std::to_string(events_) + " of " +
                                file_ + ": the pipeline called " + kind_name(kind) +
                                " where the recording has " + kind_name(k) +
                                " (different parameters or code than the recorded run)");
    }
    const auto place = get<std::uint64_t>();
    if (order_ && !is_static(kind)) {
      const std::uint64_t want = order_->next++;
      if (place != want)
        throw hal::ReplayDiverged(std::string("replay: the pipeline's call ") +
                                  std::to_string(want) + " of the run is " + kind_name(kind) +
                                  " on " + file_ + ", which the recorded run made as its call " +
                                  std::to_string(place) +
                                  ": the devices are called in another order than recorded "
                                  "(different parameters or code)");
    }
    ok_ = ok != 0;
    if (!with_arguments) outcome();
  }
  /// After the arguments: rethrows the recorded call's failure.
  void outcome() {
    if (ok_) return;
    const bool eos = get<std::uint8_t>() != 0;
    const std::string what = str();
    if (eos) throw hal::EndOfStream(what);
    throw std::runtime_error(what);
  }
  /// An argument of the call being replayed must equal the recorded call's, bit for bit.
  template <class V>
  void same(const V& recorded, const V& asked, const std::string& what) const {
    if (!(recorded == asked))
      throw hal::ReplayDiverged("replay: event " + std::to_string(events_) + " of " + file_ +
                                ": the pipeline gave " + what +
                                " other than the recorded run's (different parameters or "
                                "code)");
  }
  void same_pose(const Eigen::Isometry3d& recorded, const Eigen::Isometry3d& asked,
                 const std::string& what) const {
    same<bool>(true, recorded.matrix().topRows<3>() == asked.matrix().topRows<3>(), what);
  }
  void same_vec(const Eigen::VectorXd& recorded, const Eigen::VectorXd& asked,
                const std::string& what) const {
    same<bool>(true, recorded.size() == asked.size() && recorded == asked, what);
  }

  /// The last event read is well-formed but impossible (e.g. arrays of the wrong size).
  [[noreturn]] void refuse(const std::string& what) const { damaged(what); }

 private:
  [[noreturn]] void truncated(const std::string& what) const {
    throw std::runtime_error("replay: " + file_ + " is truncated at offset " +
                             std::to_string(block_offset_) + " (event " + std::to_string(events_) +
                             "): " + what + " runs past its end (" + std::to_string(size_) +
                             " bytes)");
  }
  [[noreturn]] void damaged(const std::string& what) const {
    throw std::runtime_error("replay: " + file_ + " is damaged at offset " +
                             std::to_string(block_offset_) + " (event " + std::to_string(events_) +
                             "): " + what);
  }
  void need(std::size_t bytes, const char* what) const {
    if (bytes > block_.size() - pos_)
      damaged(std::string(what) + " runs past the end of its event (" + block_size_text() + ")");
  }
  std::string block_size_text() const { return std::to_string(block_.size()) + " bytes"; }

  std::string file_;
  std::ifstream f_;
  std::uint64_t size_ = 0, offset_ = 0, block_offset_ = 0;
  std::string block_;
  std::size_t pos_ = 0;
  std::size_t events_ = 0;
  std::string id_;
  std::shared_ptr<CallOrder> order_;  // null: this file's calls alone, in any order
  bool ok_ = true;
};

void put_sample(Out& o, const hal::RigidBodySample& s) {
  o.put<std::int32_t>(s.id);
  o.str(s.name);
  o.put<double>(s.time_s);
  o.pose(s.pose);
  o.put<std::uint8_t>(s.valid ? 1 : 0);
  o.put<double>(s.mean_marker_error_m);
  o.put<std::int32_t>(s.markers_used);
}
hal::RigidBodySample get_sample(In& i) {
  hal::RigidBodySample s;
  s.id = i.get<std::int32_t>();
  s.name = i.str();
  s.time_s = i.get<double>();
  s.pose = i.pose();
  s.valid = i.get<std::uint8_t>() != 0;
  s.mean_marker_error_m = i.get<double>();
  s.markers_used = i.get<std::int32_t>();
  return s;
}
void put_intrinsics(Out& o, const hal::CameraIntrinsics& K) {
  o.put<std::int32_t>(K.width);
  o.put<std::int32_t>(K.height);
  for (double v : {K.fx, K.fy, K.cx, K.cy, K.min_depth_m, K.max_depth_m}) o.put<double>(v);
}
hal::CameraIntrinsics get_intrinsics(In& i) {
  hal::CameraIntrinsics K;
  K.width = i.get<std::int32_t>();
  K.height = i.get<std::int32_t>();
  for (double* v : {&K.fx, &K.fy, &K.cx, &K.cy, &K.min_depth_m, &K.max_depth_m})
    *v = i.get<double>();
  return K;
}

const auto kNoArguments = [] {};

// Runs a call, records its arguments (`args` writes them) and its result or its failure,
// returns or rethrows.
template <class Args, class F, class Put>
auto recorded(Out& o, std::uint8_t kind, Args&& args, F&& call, Put&& put) {
  try {
    auto v = call();
    o.begin(kind);
    args();
    put(v);
    return v;
  } catch (const hal::EndOfStream& e) {
    o.failed(kind, args, e, true);
    throw;
  } catch (const std::exception& e) {
    o.failed(kind, args, e, false);
    throw;
  }
}
template <class Args, class F>
void recorded_void(Out& o, std::uint8_t kind, Args&& args, F&& call) {
  try {
    call();
    o.begin(kind);
    args();
  } catch (const hal::EndOfStream& e) {
    o.failed(kind, args, e, true);
    throw;
  } catch (const std::exception& e) {
    o.failed(kind, args, e, false);
    throw;
  }
}

// ------------------------------------------------------------ tracker

class RecordingTracker final : public hal::Tracker {
 public:
  RecordingTracker(std::unique_ptr<hal::Tracker> inner, const std::string& file,
                   const std::string& id, std::shared_ptr<CallOrder> order)
      : inner_(std::move(inner)), out_(std::make_shared<Out>(file, id, std::move(order))) {
    out_->begin(kBodyNames);
    out_->strings(inner_->body_names());
    out_->begin(kRate);
    out_->put<double>(inner_->rate_hz());
  }
  std::vector<std::string> body_names() const override { return inner_->body_names(); }
  double rate_hz() const override { return inner_->rate_hz(); }
  hal::TrackerFrame next_frame() override {
    return recorded(
        *out_, kFrame, kNoArguments, [&] { return inner_->next_frame(); },
        [&](const hal::TrackerFrame& f) {
          out_->put<std::uint64_t>(f.frame_number);
          out_->put<double>(f.time_s);
          out_->put<std::uint8_t>(f.recording ? 1 : 0);
          out_->put<std::uint32_t>(static_cast<std::uint32_t>(f.bodies.size()));
          for (const auto& b : f.bodies) put_sample(*out_, b);
        });
  }
  hal::RigidBodySample measure(const std::string& body, double duration_s) override {
    return recorded(
        *out_, kMeasure,
        [&] {
          out_->str(body);
          out_->put<double>(duration_s);
        },
        [&] { return inner_->measure(body, duration_s); },
        [&](const hal::RigidBodySample& s) { put_sample(*out_, s); });
  }
  void start_recording() override {
    recorded_void(*out_, kStartRecording, kNoArguments, [&] { inner_->start_recording(); });
  }
  /// Not recorded: it may come from another thread (a page's button), and the frames that follow
  /// carry its effect (the take's end), which is what a replay reads.
  void stop_recording() override { inner_->stop_recording(); }
  std::shared_ptr<Out> out_shared() const { return out_; }

 private:
  std::unique_ptr<hal::Tracker> inner_;
  std::shared_ptr<Out> out_;
};

class ReplayTracker final : public hal::Tracker {
 public:
  ReplayTracker(const std::string& file, const std::string& id, std::shared_ptr<CallOrder> order)
      : in_(std::make_shared<In>(file, id, std::move(order))) {
    in_->expect(kBodyNames);
    names_ = in_->strings();
    in_->expect(kRate);
    rate_ = in_->get<double>();
  }
  std::vector<std::string> body_names() const override { return names_; }
  double rate_hz() const override { return rate_; }
  hal::TrackerFrame next_frame() override {
    in_->expect(kFrame);
    hal::TrackerFrame f;
    f.frame_number = in_->get<std::uint64_t>();
    f.time_s = in_->get<double>();
    f.recording = in_->get<std::uint8_t>() != 0;
    const auto n = in_->get<std::uint32_t>();
    for (std::uint32_t k = 0; k < n; ++k) f.bodies.push_back(get_sample(*in_));
    return f;
  }
  hal::RigidBodySample measure(const std::string& body, double duration_s) override {
    in_->expect(kMeasure, true);
    in_->same(in_->str(), body, "the body to measure ('" + body + "')");
    in_->same(in_->get<double>(), duration_s, "the measuring time");
    in_->outcome();
    return get_sample(*in_);
  }
  void start_recording() override { in_->expect(kStartRecording); }
  std::shared_ptr<In> in_shared() const { return in_; }
  const In& in() const { return *in_; }

 private:
  std::shared_ptr<In> in_;
  std::vector<std::string> names_;
  double rate_ = 0.0;
};

// ------------------------------------------------------------ camera

class RecordingCamera final : public hal::DepthCamera {
 public:
  RecordingCamera(std::unique_ptr<hal::DepthCamera> inner, const std::string& file,
                  const std::string& id, std::shared_ptr<CallOrder> order)
      : inner_(std::move(inner)), out_(file, id, std::move(order)) {
    out_.begin(kIntrinsics);
    put_intrinsics(out_, inner_->intrinsics());
  }
  hal::CameraIntrinsics intrinsics() const override { return inner_->intrinsics(); }
  hal::DepthFrame capture() override {
    return recorded(
        out_, kCapture, kNoArguments, [&] { return inner_->capture(); },
        [&](const hal::DepthFrame& f) {
          out_.put<double>(f.time_s);
          put_intrinsics(out_, f.intrinsics);
          out_.array(f.depth_m);
          out_.array(f.raw);
          out_.array(f.valid);
          out_.flush();
        });
  }

 private:
  std::unique_ptr<hal::DepthCamera> inner_;
  Out out_;
};

class ReplayCamera final : public hal::DepthCamera {
 public:
  ReplayCamera(const std::string& file, const std::string& id, std::shared_ptr<CallOrder> order)
      : in_(file, id, std::move(order)) {
    in_.expect(kIntrinsics);
    K_ = get_intrinsics(in_);
  }
  hal::CameraIntrinsics intrinsics() const override { return K_; }
  const In& in() const { return in_; }
  hal::DepthFrame capture() override {
    in_.expect(kCapture);
    hal::DepthFrame f;
    f.time_s = in_.get<double>();
    f.intrinsics = get_intrinsics(in_);
    f.depth_m = in_.array<float>();
    f.raw = in_.array<std::uint16_t>();
    f.valid = in_.array<std::uint8_t>();
    const auto& K = f.intrinsics;
    const bool sized = K.width > 0 && K.height > 0 && K.width <= 8192 && K.height <= 8192 &&
                       f.depth_m.size() == f.pixel_count() && f.valid.size() == f.pixel_count() &&
                       (f.raw.empty() || f.raw.size() == f.pixel_count());
    if (!sized)
      in_.refuse("a depth frame whose arrays do not match its " + std::to_string(K.width) + " x " +
                 std::to_string(K.height) + " pixels");
    f.derive_from_depth_m();
    return f;
  }

 private:
  In in_;
  hal::CameraIntrinsics K_;
};

// ------------------------------------------------------------ robot

void put_tool_traj(Out& o, const hal::ToolPoseTrajectory& t) {
  o.put<std::uint32_t>(static_cast<std::uint32_t>(t.size()));
  for (const auto& w : t) {
    o.pose(w.pose);
    o.put<std::uint8_t>(w.motion == hal::MotionType::Linear ? 1 : 0);
    o.put<double>(w.speed_m_s);
    o.put<double>(w.joint_speed_fraction);
  }
}

class RecordingRobot final : public hal::Robot {
 public:
  RecordingRobot(std::unique_ptr<hal::Robot> inner, const std::string& file, const std::string& id,
                 std::shared_ptr<CallOrder> order)
      : inner_(std::move(inner)), out_(std::make_unique<Out>(file, id, std::move(order))) {
    out_->begin(kJointNames);
    out_->strings(inner_->joint_names());
    out_->begin(kLower);
    out_->vec(inner_->lower_limits_rad());
    out_->begin(kUpper);
    out_->vec(inner_->upper_limits_rad());
    out_->begin(kMaxSpeed);
    out_->vec(inner_->max_speed_rad_s());
  }
  void connect() override {
    recorded_void(*out_, kConnect, kNoArguments, [&] { inner_->connect(); });
  }
  void disconnect() override {
    recorded_void(*out_, kDisconnect, kNoArguments, [&] { inner_->disconnect(); });
  }
  void set_servo(bool on) override {
    recorded_void(
        *out_, kSetServo, [&] { out_->put<std::uint8_t>(on ? 1 : 0); },
        [&] { inner_->set_servo(on); });
  }
  bool servo_on() const override {
    return recorded(
        *out_, kServoOn, kNoArguments, [&] { return inner_->servo_on(); },
        [&](bool v) { out_->put<std::uint8_t>(v ? 1 : 0); });
  }
  std::vector<std::string> joint_names() const override { return inner_->joint_names(); }
  Eigen::VectorXd lower_limits_rad() const override { return inner_->lower_limits_rad(); }
  Eigen::VectorXd upper_limits_rad() const override { return inner_->upper_limits_rad(); }
  Eigen::VectorXd max_speed_rad_s() const override { return inner_->max_speed_rad_s(); }
  hal::JointState joint_state() override {
    return recorded(
        *out_, kJointState, kNoArguments, [&] { return inner_->joint_state(); },
        [&](const hal::JointState& s) {
          out_->put<double>(s.time_s);
          out_->put<std::uint32_t>(static_cast<std::uint32_t>(s.names.size()));
          for (const auto& n : s.names) out_->str(n);
          out_->vec(s.position_rad);
          out_->vec(s.velocity_rad_s);
        });
  }
  Eigen::Isometry3d flange_pose() override {
    return recorded(
        *out_, kFlangePose, kNoArguments, [&] { return inner_->flange_pose(); },
        [&](const Eigen::Isometry3d& T) { out_->pose(T); });
  }
  Eigen::Isometry3d forward_kinematics(const Eigen::VectorXd& q) const override {
    return recorded(
        *out_, kForward, [&] { out_->vec(q); }, [&] { return inner_->forward_kinematics(q); },
        [&](const Eigen::Isometry3d& T) { out_->pose(T); });
  }
  hal::IkResult inverse_kinematics(const Eigen::Isometry3d& T,
                                   const std::optional<Eigen::VectorXd>& seed) const override {
    return recorded(
        *out_, kInverse,
        [&] {
          out_->pose(T);
          out_->put<std::uint8_t>(seed ? 1 : 0);
          out_->vec(seed ? *seed : Eigen::VectorXd());
        },
        [&] { return inner_->inverse_kinematics(T, seed); },
        [&](const hal::IkResult& r) {
          out_->put<std::uint8_t>(r.ok ? 1 : 0);
          out_->vec(r.position_rad);
          out_->str(r.error);
        });
  }
  void start(const hal::ToolPoseTrajectory& t) override {
    recorded_void(
        *out_, kStartTool, [&] { put_tool_traj(*out_, t); }, [&] { inner_->start(t); });
  }
  void start(const hal::JointTrajectory& t) override {
    recorded_void(
        *out_, kStartJoint,
        [&] {
          out_->put<std::uint32_t>(static_cast<std::uint32_t>(t.size()));
          for (const auto& w : t) {
            out_->put<double>(w.time_from_start_s);
            out_->vec(w.position_rad);
          }
        },
        [&] { inner_->start(t); });
  }
  bool motion_done() override {
    return recorded(
        *out_, kMotionDone, kNoArguments, [&] { return inner_->motion_done(); },
        [&](bool v) { out_->put<std::uint8_t>(v ? 1 : 0); });
  }
  void wait_motion_done() override {
    recorded_void(*out_, kWaitDone, kNoArguments, [&] { inner_->wait_motion_done(); });
    out_->flush();
  }

 private:
  std::unique_ptr<hal::Robot> inner_;
  std::unique_ptr<Out> out_;  // written from const methods too
};

class ReplayRobot final : public hal::Robot {
 public:
  ReplayRobot(const std::string& file, const std::string& id, std::shared_ptr<CallOrder> order)
      : in_(std::make_unique<In>(file, id, std::move(order))) {
    in_->expect(kJointNames);
    names_ = in_->strings();
    in_->expect(kLower);
    lower_ = in_->vec();
    in_->expect(kUpper);
    upper_ = in_->vec();
    in_->expect(kMaxSpeed);
    max_speed_ = in_->vec();
    const auto n = static_cast<Eigen::Index>(names_.size());
    if (lower_.size() != n || upper_.size() != n || max_speed_.size() != n)
      in_->refuse("joint limits and speeds for another number of joints than the " +
                  std::to_string(n) + " named");
  }
  // A joint vector the pipeline indexes by joint: it must have one value per joint.
  Eigen::VectorXd joints() const {
    Eigen::VectorXd q = in_->vec();
    if (q.size() != static_cast<Eigen::Index>(names_.size()))
      in_->refuse(std::to_string(q.size()) + " joint values for " + std::to_string(names_.size()) +
                  " joints");
    return q;
  }
  void connect() override { in_->expect(kConnect); }
  void disconnect() override { in_->expect(kDisconnect); }
  void set_servo(bool on) override {
    in_->expect(kSetServo, true);
    in_->same<bool>(in_->get<std::uint8_t>() != 0, on, "the servo's state");
    in_->outcome();
  }
  bool servo_on() const override {
    in_->expect(kServoOn);
    return in_->get<std::uint8_t>() != 0;
  }
  std::vector<std::string> joint_names() const override { return names_; }
  Eigen::VectorXd lower_limits_rad() const override { return lower_; }
  Eigen::VectorXd upper_limits_rad() const override { return upper_; }
  Eigen::VectorXd max_speed_rad_s() const override { return max_speed_; }
  hal::JointState joint_state() override {
    in_->expect(kJointState);
    hal::JointState s;
    s.time_s = in_->get<double>();
    s.names = in_->strings();
    s.position_rad = joints();
    s.velocity_rad_s = joints();
    return s;
  }
  Eigen::Isometry3d flange_pose() override {
    in_->expect(kFlangePose);
    return in_->pose();
  }
  Eigen::Isometry3d forward_kinematics(const Eigen::VectorXd& q) const override {
    in_->expect(kForward, true);
    in_->same_vec(in_->vec(), q, "the joint values for forward kinematics");
    in_->outcome();
    return in_->pose();
  }
  hal::IkResult inverse_kinematics(const Eigen::Isometry3d& T,
                                   const std::optional<Eigen::VectorXd>& seed) const override {
    in_->expect(kInverse, true);
    in_->same_pose(in_->pose(), T, "the flange pose for inverse kinematics");
    const bool seeded = in_->get<std::uint8_t>() != 0;
    const Eigen::VectorXd recorded_seed = in_->vec();
    in_->same<bool>(seeded, seed.has_value(), "the start (or none) for inverse kinematics");
    if (seed) in_->same_vec(recorded_seed, *seed, "the start for inverse kinematics");
    in_->outcome();
    hal::IkResult r;
    r.ok = in_->get<std::uint8_t>() != 0;
    r.position_rad = r.ok ? joints() : in_->vec();
    r.error = in_->str();
    return r;
  }
  void start(const hal::ToolPoseTrajectory& t) override {
    in_->expect(kStartTool, true);
    const auto n = in_->get<std::uint32_t>();
    in_->same<std::size_t>(n, t.size(),
                           "the number of waypoints (" + std::to_string(t.size()) + ")");
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::string w = "waypoint " + std::to_string(k) + " of a trajectory";
      in_->same_pose(in_->pose(), t[k].pose, w);
      in_->same<bool>(in_->get<std::uint8_t>() != 0, t[k].motion == hal::MotionType::Linear, w);
      in_->same(in_->get<double>(), t[k].speed_m_s, w);
      in_->same(in_->get<double>(), t[k].joint_speed_fraction, w);
    }
    in_->outcome();
  }
  void start(const hal::JointTrajectory& t) override {
    in_->expect(kStartJoint, true);
    const auto n = in_->get<std::uint32_t>();
    in_->same<std::size_t>(n, t.size(), "the number of joint waypoints");
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::string w = "waypoint " + std::to_string(k) + " of a joint trajectory";
      in_->same(in_->get<double>(), t[k].time_from_start_s, w);
      in_->same_vec(in_->vec(), t[k].position_rad, w);
    }
    in_->outcome();
  }
  bool motion_done() override {
    in_->expect(kMotionDone);
    return in_->get<std::uint8_t>() != 0;
  }
  void wait_motion_done() override { in_->expect(kWaitDone); }
  const In& in() const { return *in_; }

 private:
  std::unique_ptr<In> in_;
  std::vector<std::string> names_;
  Eigen::VectorXd lower_, upper_, max_speed_;
};
}  // namespace

RecordingFiles::RecordingFiles(const std::string& dir)
    : tracker((std::filesystem::path(dir) / "tracker.rec").string()),
      camera((std::filesystem::path(dir) / "camera.rec").string()),
      robot((std::filesystem::path(dir) / "robot.rec").string()) {}

std::unique_ptr<hal::Tracker> record_tracker(std::unique_ptr<hal::Tracker> inner,
                                             const std::string& file, const std::string& id,
                                             std::shared_ptr<CallOrder> order) {
  return std::make_unique<RecordingTracker>(std::move(inner), file, id, std::move(order));
}
std::unique_ptr<hal::DepthCamera> record_camera(std::unique_ptr<hal::DepthCamera> inner,
                                                const std::string& file, const std::string& id,
                                                std::shared_ptr<CallOrder> order) {
  return std::make_unique<RecordingCamera>(std::move(inner), file, id, std::move(order));
}
std::unique_ptr<hal::Robot> record_robot(std::unique_ptr<hal::Robot> inner, const std::string& file,
                                         const std::string& id, std::shared_ptr<CallOrder> order) {
  return std::make_unique<RecordingRobot>(std::move(inner), file, id, std::move(order));
}

std::function<bool()> record_demonstration_done(hal::Tracker& t, std::function<bool()> done) {
  auto* rec = dynamic_cast<RecordingTracker*>(&t);
  if (!rec) throw std::invalid_argument("record_demonstration_done: not a recording tracker");
  if (!done) return {};
  std::shared_ptr<Out> out = rec->out_shared();
  return [out, done] {
    return recorded(
        *out, kTeachDone, kNoArguments, [&] { return done(); },
        [&](bool v) { out->put<std::uint8_t>(v ? 1 : 0); });
  };
}

std::unique_ptr<hal::Tracker> replay_tracker(const std::string& file, const std::string& id,
                                             std::shared_ptr<CallOrder> order) {
  return std::make_unique<ReplayTracker>(file, id, std::move(order));
}
std::unique_ptr<hal::DepthCamera> replay_camera(const std::string& file, const std::string& id,
                                                std::shared_ptr<CallOrder> order) {
  return std::make_unique<ReplayCamera>(file, id, std::move(order));
}
std::unique_ptr<hal::Robot> replay_robot(const std::string& file, const std::string& id,
                                         std::shared_ptr<CallOrder> order) {
  return std::make_unique<ReplayRobot>(file, id, std::move(order));
}

void check_replay_finished(const hal::Tracker& t, const hal::DepthCamera& c, const hal::Robot& r) {
  std::string left;
  auto add = [&](const std::string& u) {
    if (!u.empty()) left += (left.empty() ? "" : "; ") + u;
  };
  if (const auto* x = dynamic_cast<const ReplayTracker*>(&t)) add(x->in().unread());
  if (const auto* x = dynamic_cast<const ReplayCamera*>(&c)) add(x->in().unread());
  if (const auto* x = dynamic_cast<const ReplayRobot*>(&r)) add(x->in().unread());
  if (!left.empty()) throw std::runtime_error("replay: " + left);
}

std::function<bool()> replay_demonstration_done(hal::Tracker& t) {
  auto* rep = dynamic_cast<ReplayTracker*>(&t);
  if (!rep) throw std::invalid_argument("replay_demonstration_done: not a replay tracker");
  std::shared_ptr<In> in = rep->in_shared();
  return [in] {
    in->expect(kTeachDone);
    return in->get<std::uint8_t>() != 0;
  };
}

}  // namespace tracetwin::drivers
