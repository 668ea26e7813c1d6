#include "tracetwin/sim/mixed_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tracetwin::sim {

namespace {
std::string listed(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "none" : out;
}
bool contains(const std::vector<std::string>& names, const std::string& n) {
  return std::find(names.begin(), names.end(), n) != names.end();
}
// The mean of poses that differ by noise: positions averaged, unit quaternions averaged in one
// hemisphere (as hal::Tracker::measure does).
Eigen::Isometry3d mean_pose(const std::vector<Eigen::Isometry3d>& poses) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  for (const auto& T : poses) {
    const Eigen::Quaterniond r(T.linear());
    Eigen::Vector4d v(r.w(), r.x(), r.y(), r.z());
    if (v.dot(q) < 0.0) v = -v;
    q += v;
    t += T.translation();
  }
  q.normalize();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
  out.translation() = t / static_cast<double>(poses.size());
  return out;
}
}  // namespace

MixedTracker::MixedTracker(std::shared_ptr<World> world, std::unique_ptr<hal::Tracker> twin,
                           std::unique_ptr<hal::Tracker> real, const MixedTrackerSettings& settings)
    : world_(std::move(world)),
      twin_(std::move(twin)),
      real_(std::move(real)),
      settings_(settings),
      real_names_(real_->body_names()) {
  const std::string who = "mixed tracker: ";
  const auto twin_names = twin_->body_names();
  for (const auto& n : {settings_.pen_body, settings_.work_body})
    if (!contains(real_names_, n))
      throw std::runtime_error(who + "the real tracker must stream the pen and the work ('" +
                               settings_.pen_body + "', '" + settings_.work_body +
                               "'); it streams: " + listed(real_names_));
  for (const auto& n : real_names_) {
    if (!contains(twin_names, n))
      throw std::runtime_error(who + "the real tracker streams '" + n +
                               "', a body the twin does not have (it has: " + listed(twin_names) +
                               ")");
    if (n != settings_.pen_body && n != settings_.work_body)
      throw std::runtime_error(who + "'" + n +
                               "' is on the twin's robot: the real tracker cannot see it; list "
                               "only the pen and the work in real.bodies");
  }
  if (std::abs(real_->rate_hz() - twin_->rate_hz()) > 1e-9 * twin_->rate_hz())
    throw std::runtime_error(who + "the real tracker runs at " + std::to_string(real_->rate_hz()) +
                             " Hz, the twin's at " + std::to_string(twin_->rate_hz()) +
                             ": set twin.rate_hz to the real rate (the twin keeps the person's "
                             "pace frame by frame)");
  pen_ = world_->body_id(settings_.pen_body);
  work_ = world_->body_id(settings_.work_body);
  T_world_tracker_ = world_->T_world_tracker();
  const hal::RigidBodySample w = real_->measure(settings_.work_body, settings_.place_measure_s);
  if (!w.valid)
    throw std::runtime_error(who + "the real tracker does not see the work body '" +
                             settings_.work_body + "': the twin's work cannot be placed at it");
  place_work(w.pose);
  thread_ = std::thread([this] { receive(); });
}

MixedTracker::~MixedTracker() {
  {
    std::lock_guard<std::mutex> l(m_);
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

void MixedTracker::receive() {
  for (;;) {
    {
      std::lock_guard<std::mutex> l(m_);
      if (stop_) return;
    }
    hal::TrackerFrame f;
    try {
      f = real_->next_frame();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> l(m_);
      error_ = std::string("mixed tracker: the real tracker: ") + e.what();
      arrived_.notify_all();
      return;
    }
    std::lock_guard<std::mutex> l(m_);
    if (in_take_) queue_.push_back(f);
    latest_ = std::move(f);
    arrived_.notify_all();
  }
}

void MixedTracker::start_recording() {
  {
    std::lock_guard<std::mutex> l(m_);
    queue_.clear();
    in_take_ = true;
    take_began_ = false;
  }
  real_->start_recording();
}

hal::TrackerFrame MixedTracker::take_real() {
  std::unique_lock<std::mutex> l(m_);
  arrived_.wait(l, [&] { return !error_.empty() || (in_take_ ? !queue_.empty() : bool(latest_)); });
  if (!error_.empty()) throw std::runtime_error(error_);
  if (!in_take_) return *latest_;
  hal::TrackerFrame f = std::move(queue_.front());
  queue_.pop_front();
  if (f.recording) {
    take_began_ = true;
  } else if (take_began_) {  // the take has ended: the twin runs at its own pace again
    in_take_ = take_began_ = false;
    queue_.clear();
  }
  return f;
}

void MixedTracker::place_work(const Eigen::Isometry3d& T_tracker_work) {
  placed_ = T_world_tracker_ * T_tracker_work;
  world_->set_mocap_pose(work_, placed_);
  ++placements_;
}

void MixedTracker::follow_work(const hal::RigidBodySample& work) {
  if (!work.valid) return;
  const Eigen::Isometry3d T = T_world_tracker_ * work.pose;
  const double d = (T.translation() - placed_.translation()).norm();
  const double a = Eigen::AngleAxisd(placed_.linear().transpose() * T.linear()).angle();
  if (d <= 1e-3 * settings_.moved_mm && a <= settings_.moved_deg * M_PI / 180.0) {
    away_.clear();
    return;
  }
  away_.push_back(work.pose);
  if (static_cast<double>(away_.size()) < settings_.moved_s * twin_->rate_hz()) return;
  place_work(mean_pose(away_));
  away_.clear();
}

hal::TrackerFrame MixedTracker::next_frame() {
  const hal::TrackerFrame real = take_real();
  const hal::RigidBodySample& pen = real.body(settings_.pen_body);
  if (pen.valid) world_->set_mocap_pose(pen_, T_world_tracker_ * pen.pose);
  follow_work(real.body(settings_.work_body));
  hal::TrackerFrame f = twin_->next_frame();  // the twin's clock advances one period
  for (auto& b : f.bodies) {
    if (!contains(real_names_, b.name)) continue;
    b = real.body(b.name);
    b.time_s = f.time_s;
  }
  f.recording = real.recording;
  return f;
}

}  // namespace tracetwin::sim
