#include "tracetwin/sim/ground_truth.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace tracetwin::sim {

namespace {
using V3 = Eigen::Vector3d;

// Appends the segment a→b sampled every `h` (a included, b excluded); the normal turns from na
// to nb along it.
void add_segment(TaskCurve& c, const V3& a, const V3& b, const V3& na, const V3& nb, double h) {
  const double L = (b - a).norm();
  const int k = std::max(1, static_cast<int>(std::ceil(L / h)));
  for (int i = 0; i < k; ++i) {
    const double u = static_cast<double>(i) / k;
    c.points.push_back(a + (b - a) * u);
    c.normals.push_back((na * (1.0 - u) + nb * u).normalized());
  }
}
void add_segment(TaskCurve& c, const V3& a, const V3& b, const V3& n, double h) {
  add_segment(c, a, b, n, n, h);
}

TaskCurve polyline(const std::string& name, const std::vector<V3>& corners, const V3& n, double h,
                   bool closed) {
  TaskCurve c{name, {}, {}, closed};
  for (std::size_t i = 0; i + 1 < corners.size(); ++i)
    add_segment(c, corners[i], corners[i + 1], n, h);
  if (closed) {
    add_segment(c, corners.back(), corners.front(), n, h);
    c.points.push_back(corners.front());
  } else {
    c.points.push_back(corners.back());
  }
  c.normals.push_back(n);
  return c;
}

TaskCurve arc(const std::string& name, const V3& centre, double r, double a0, double a1, double h,
              bool closed) {
  TaskCurve c{name, {}, {}, closed};
  const int k = std::max(2, static_cast<int>(std::ceil(r * std::abs(a1 - a0) / h)));
  for (int i = 0; i <= k; ++i) {
    const double a = a0 + (a1 - a0) * i / k;
    c.points.push_back(centre + r * V3(std::cos(a), std::sin(a), 0.0));
    c.normals.push_back(V3::UnitZ());
  }
  return c;
}

// The tasks the workpiece file declares as data: <text name="task:NAME" data="x y z nx ny nz
// ..."/>, a polyline in the workpiece body's frame (m) with the surface normal at each vertex
// (turning linearly along each leg), closed when its last vertex is its first. A <text>, not a
// <numeric>: MuJoCo's parser caps a numeric's data at 500 numbers.
void add_data_tasks(const World& w, double h, std::map<std::string, TaskCurve>& out) {
  const mjModel* m = w.model();
  const std::string prefix = "task:";
  for (int i = 0; i < m->ntext; ++i) {
    const std::string key = m->names + m->name_textadr[i];
    if (key.rfind(prefix, 0) != 0) continue;
    const std::string name = key.substr(prefix.size());
    const std::string where = "workpiece " + w.config().workpiece + ": text '" + key + "'";
    std::istringstream in(m->text_data + m->text_adr[i]);
    std::vector<double> d;
    for (std::string word; in >> word;) {
      std::size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(word, &used);
      } catch (const std::exception&) {
      }
      if (used != word.size() || !std::isfinite(v))
        throw std::invalid_argument(where + ": '" + word + "' is not a number");
      d.push_back(v);
    }
    if (name.empty() || d.size() % 6 != 0 || d.size() < 12)
      throw std::invalid_argument(where + ": expected a name and x y z nx ny nz for each of at "
                                  "least two vertices (" + std::to_string(d.size()) + " numbers)");
    std::vector<V3> p, nrm;
    for (std::size_t k = 0; k < d.size(); k += 6) {
      p.emplace_back(d[k], d[k + 1], d[k + 2]);
      const V3 nk(d[k + 3], d[k + 4], d[k + 5]);
      if (!(nk.norm() > 1e-9))
        throw std::invalid_argument(where + ": vertex " + std::to_string(k / 6) + " has no normal");
      nrm.push_back(nk.normalized());
    }
    const bool closed = p.size() > 2 && (p.front() - p.back()).norm() < 1e-9;
    TaskCurve c{name, {}, {}, closed};
    for (std::size_t k = 0; k + 1 < p.size(); ++k)
      add_segment(c, p[k], p[k + 1], nrm[k], nrm[k + 1], h);
    c.points.push_back(p.back());
    c.normals.push_back(nrm.back());
    if (!out.emplace(name, std::move(c)).second)
      throw std::invalid_argument(where + ": the task '" + name + "' is given twice");
  }
}

// The workpiece's task curves in its body's frame: those of its `wp_body` geom when that is a
// box or a cylinder (its top edges and lines on its top), and those its file declares.
std::map<std::string, TaskCurve> workpiece_curves(const World& w, double h) {
  std::map<std::string, TaskCurve> out;
  add_data_tasks(w, h, out);
  const mjModel* m = w.model();
  const int g = mj_name2id(m, mjOBJ_GEOM, "wp_body");
  if (g < 0 || (m->geom_type[g] != mjGEOM_BOX && m->geom_type[g] != mjGEOM_CYLINDER)) return out;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // geom in its body
  T.translation() = V3(m->geom_pos[3 * g], m->geom_pos[3 * g + 1], m->geom_pos[3 * g + 2]);
  T.linear() = Eigen::Quaterniond(m->geom_quat[4 * g], m->geom_quat[4 * g + 1],
                                  m->geom_quat[4 * g + 2], m->geom_quat[4 * g + 3])
                   .toRotationMatrix();
  const double* s = m->geom_size + 3 * g;
  auto put = [&](TaskCurve c) {
    for (auto& p : c.points) p = T * p;
    for (auto& n : c.normals) n = T.linear() * n;
    const std::string name = c.name;
    if (!out.emplace(name, std::move(c)).second)
      throw std::invalid_argument("workpiece " + w.config().workpiece + ": task '" + name +
                                  "' is given twice (the box and cylinder edges are built in)");
  };
  const V3 up = V3::UnitZ();
  switch (m->geom_type[g]) {
    case mjGEOM_BOX: {
      const double hx = s[0], hy = s[1], top = s[2];
      put(polyline("top_front_edge", {V3(-hx, -hy, top), V3(hx, -hy, top)}, up, h, false));
      put(polyline("top_corner", {V3(-hx, -hy, top), V3(hx, -hy, top), V3(hx, hy, top)}, up, h,
                   false));
      put(polyline("top_outline",
                   {V3(-hx, -hy, top), V3(hx, -hy, top), V3(hx, hy, top), V3(-hx, hy, top)}, up, h,
                   true));
      put(polyline("surface_line", {V3(-0.6 * hx, -0.4 * hy, top), V3(0.6 * hx, 0.4 * hy, top)}, up,
                   h, false));
      put(arc("surface_arc", V3(0, 0, top), 0.6 * std::min(hx, hy), -0.5 * M_PI, 0.5 * M_PI, h,
              false));
      break;
    }
    case mjGEOM_CYLINDER: {
      const double r = s[0], top = s[1];
      put(arc("top_edge", V3(0, 0, top), r, 0.0, 2.0 * M_PI, h, true));
      put(arc("top_arc", V3(0, 0, top), r, -0.5 * M_PI, 0.5 * M_PI, h, false));
      break;
    }
    default:
      break;
  }
  return out;
}
}  // namespace

GroundTruth::GroundTruth(std::shared_ptr<const World> world) : world_(std::move(world)) {}

Eigen::Isometry3d GroundTruth::T_tracker_world() const {
  return world_->T_world_tracker().inverse();
}
Eigen::Isometry3d GroundTruth::flange() const {
  return T_tracker_world() * world_->site_pose(world_->site_id("tool0"));
}
Eigen::Isometry3d GroundTruth::tcp() const {
  return T_tracker_world() * world_->site_pose(world_->site_id("tcp"));
}
Eigen::Vector3d GroundTruth::pen_tip() const {
  return T_tracker_world() * world_->site_pose(world_->site_id("pen_tip")).translation();
}
Eigen::Isometry3d GroundTruth::pen() const {
  return T_tracker_world() * world_->body_pose(world_->body_id("pen"));
}
Eigen::Isometry3d GroundTruth::scanner() const {
  return T_tracker_world() * world_->camera_pose(world_->camera_id("kinect_depth"));
}
Eigen::Isometry3d GroundTruth::work() const {
  return T_tracker_world() * world_->site_pose(world_->site_id("work_frame"));
}

std::vector<std::string> GroundTruth::curve_names() const {
  std::vector<std::string> n;
  for (const auto& kv : workpiece_curves(*world_, 1e-2)) n.push_back(kv.first);
  return n;
}

TaskCurve GroundTruth::curve_in_workpiece(const std::string& name, double h) const {
  if (!(h > 0.0)) throw std::invalid_argument("ground truth: spacing must be > 0");
  auto all = workpiece_curves(*world_, h);
  auto it = all.find(name);
  if (it == all.end()) {
    std::string known;
    for (const auto& kv : all) known += (known.empty() ? "" : ", ") + kv.first;
    throw std::invalid_argument(
        "the workpiece " + world_->config().workpiece + " has no task curve '" + name +
        "' (it has: " + (known.empty() ? "none" : known) +
        "; a file declares one as <custom><text name=\"task:NAME\" data=\"x y z nx ny nz "
        "...\"/>)");
  }
  return it->second;
}

TaskCurve GroundTruth::curve(const std::string& name, double h) const {
  TaskCurve c = curve_in_workpiece(name, h);
  const Eigen::Isometry3d T = T_tracker_world() * world_->body_pose(world_->body_id("workpiece"));
  for (auto& p : c.points) p = T * p;
  for (auto& n : c.normals) n = T.linear() * n;
  return c;
}

}  // namespace tracetwin::sim
