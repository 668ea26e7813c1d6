// The twin's visible geometry as plain data, for a view of the cell (tracetwin ui): each
// geom's shape, size, place on its body and colour, meshes with their triangles. MuJoCo stays
// inside sim/src.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tracetwin/sim/world.hpp"

namespace tracetwin::sim {

struct SceneGeom {
  /// "plane", "sphere", "capsule", "ellipsoid", "cylinder", "box" or "mesh" (MuJoCo's types).
  std::string type;
  int body = -1;
  std::string body_name;
  /// MuJoCo's size: half extents (box), radius and half length (cylinder, capsule), radius
  /// (sphere), half sizes (plane: x, y), metres.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_body_geom = Eigen::Isometry3d::Identity();
  std::array<float, 4> rgba{0.7f, 0.7f, 0.7f, 1.0f};
  std::vector<float> vertices;  ///< mesh: x, y, z in the geom's frame, metres
  std::vector<int> faces;       ///< mesh: three vertex indices per triangle
};

/// Every geom a person would see (alpha > 0, not in MuJoCo's hidden groups 3-5), with the
/// colour of its material where it has one.
std::vector<SceneGeom> scene_geometry(const World& world);

/// The name of body `id` (empty for the world body).
std::string body_name(const World& world, int id);

}  // namespace tracetwin::sim
