#include "tracetwin/sim/ground_truth.hpp"

#include <algorithm>
#include <cmath>
#include <map>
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

// The curves of the workpiece geom `wp_body`, in the workpiece body's frame.
std::map<std::string, TaskCurve> workpiece_curves(const World& w, double h) {
  const mjModel* m = w.model();
  const int g = w.geom_id("wp_body");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // geom in its body
  T.translation() = V3(m->geom_pos[3 * g], m->geom_pos[3 * g + 1], m->geom_pos[3 * g + 2]);
  T.linear() = Eigen::Quaterniond(m->geom_quat[4 * g], m->geom_quat[4 * g + 1],
                                  m->geom_quat[4 * g + 2], m->geom_quat[4 * g + 3])
                   .toRotationMatrix();
  const double* s = m->geom_size + 3 * g;
  std::map<std::string, TaskCurve> out;
  auto put = [&](TaskCurve c) {
    for (auto& p : c.points) p = T * p;
    for (auto& n : c.normals) n = T.linear() * n;
    out[c.name] = std::move(c);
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
    case mjGEOM_MESH: {
      // The front top edge of the wave slab: the mesh vertices with the smallest y among the
      // upper ones, ordered in x; it is exactly the rendered and ray-cast edge.
      const int mesh = m->geom_dataid[g];
      const int v0 = m->mesh_vertadr[mesh], nv = m->mesh_vertnum[mesh];
      std::vector<V3> v;
      double ymin = 1e9, zmin = 1e9;
      for (int i = 0; i < nv; ++i) {
        const float* p = m->mesh_vert + 3 * (v0 + i);
        v.emplace_back(T * V3(p[0], p[1], p[2]));
        ymin = std::min(ymin, v.back().y());
        zmin = std::min(zmin, v.back().z());
      }
      std::vector<V3> edge;  // front (smallest y) and not on the bottom face
      for (const auto& p : v)
        if (std::abs(p.y() - ymin) < 1e-6 && p.z() > zmin + 1e-6) edge.push_back(p);
      std::sort(edge.begin(), edge.end(), [](const V3& a, const V3& b) { return a.x() < b.x(); });
      // The mesh stands for the smooth wave z = 60 + 15 sin(2πx / 160) mm in 2.5 mm facets,
      // whose normals step by up to 3.3°. The wave's normal at a vertex is the mean of its two
      // facets' (their chord slopes average to the derivative there, to h² f‴ / 6: 0.004°), and
      // along a facet it turns from one vertex's to the next: that is the truth the tool's
      // orientation is judged by, not the facet's (up to 1.65° off the wave mid-way).
      TaskCurve c{"front_top_edge", {}, {}, false};
      std::vector<V3> facet;
      for (std::size_t i = 0; i + 1 < edge.size(); ++i) {
        const V3 t = (edge[i + 1] - edge[i]).normalized();
        facet.push_back(t.cross(V3::UnitY()).normalized());  // top surface normal, +z side
      }
      // At the two end vertices the turn is carried on from the neighbouring facets.
      auto at_vertex = [&](std::size_t i) {
        const std::size_t n = facet.size();
        if (n < 2) return facet.front();
        if (i == 0) return V3((1.5 * facet[0] - 0.5 * facet[1]).normalized());
        if (i >= n) return V3((1.5 * facet[n - 1] - 0.5 * facet[n - 2]).normalized());
        return V3((facet[i - 1] + facet[i]).normalized());
      };
      for (std::size_t i = 0; i + 1 < edge.size(); ++i)
        add_segment(c, edge[i], edge[i + 1], at_vertex(i), at_vertex(i + 1), h);
      c.points.push_back(edge.back());
      c.normals.push_back(at_vertex(edge.size() - 1));
      out[c.name] = std::move(c);  // the vertices are already in the body frame
      break;
    }
    default:
      throw std::invalid_argument(
          "ground truth: workpiece geom wp_body has a type with no task "
          "curves (box, cylinder or mesh expected)");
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
    throw std::invalid_argument("the workpiece " + world_->config().workpiece +
                                " has no task curve '" + name + "' (it has: " + known + ")");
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
