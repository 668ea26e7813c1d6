#include "tracetwin/sim/scene_geometry.hpp"

#include <mujoco/mujoco.h>

namespace tracetwin::sim {

std::string body_name(const World& world, int id) {
  const mjModel* m = world.model();
  if (id <= 0 || id >= m->nbody) return {};
  const char* n = mj_id2name(m, mjOBJ_BODY, id);
  return n ? n : "body" + std::to_string(id);
}

std::vector<SceneGeom> scene_geometry(const World& world) {
  const mjModel* m = world.model();
  std::vector<SceneGeom> out;
  for (int g = 0; g < m->ngeom; ++g) {
    const int group = m->geom_group[g];
    std::array<float, 4> rgba{m->geom_rgba[4 * g], m->geom_rgba[4 * g + 1], m->geom_rgba[4 * g + 2],
                              m->geom_rgba[4 * g + 3]};
    if (const int mat = m->geom_matid[g]; mat >= 0)
      for (int k = 0; k < 4; ++k) rgba[static_cast<std::size_t>(k)] = m->mat_rgba[4 * mat + k];
    if (group >= 3 || rgba[3] <= 0.0f) continue;
    SceneGeom s;
    switch (m->geom_type[g]) {
      case mjGEOM_PLANE: s.type = "plane"; break;
      case mjGEOM_SPHERE: s.type = "sphere"; break;
      case mjGEOM_CAPSULE: s.type = "capsule"; break;
      case mjGEOM_ELLIPSOID: s.type = "ellipsoid"; break;
      case mjGEOM_CYLINDER: s.type = "cylinder"; break;
      case mjGEOM_BOX: s.type = "box"; break;
      case mjGEOM_MESH: s.type = "mesh"; break;
      default: continue;  // height fields and others: not in the cell's models
    }
    s.body = m->geom_bodyid[g];
    s.body_name = body_name(world, s.body);
    s.size = Eigen::Vector3d(m->geom_size[3 * g], m->geom_size[3 * g + 1], m->geom_size[3 * g + 2]);
    s.T_body_geom.translation() =
        Eigen::Vector3d(m->geom_pos[3 * g], m->geom_pos[3 * g + 1], m->geom_pos[3 * g + 2]);
    s.T_body_geom.linear() = Eigen::Quaterniond(m->geom_quat[4 * g], m->geom_quat[4 * g + 1],
                                                m->geom_quat[4 * g + 2], m->geom_quat[4 * g + 3])
                                 .normalized()
                                 .toRotationMatrix();
    s.rgba = rgba;
    if (m->geom_type[g] == mjGEOM_MESH) {
      const int mesh = m->geom_dataid[g];
      const int v0 = m->mesh_vertadr[mesh], nv = m->mesh_vertnum[mesh];
      const int f0 = m->mesh_faceadr[mesh], nf = m->mesh_facenum[mesh];
      s.vertices.assign(m->mesh_vert + 3 * v0, m->mesh_vert + 3 * (v0 + nv));
      s.faces.assign(m->mesh_face + 3 * f0, m->mesh_face + 3 * (f0 + nf));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace tracetwin::sim
