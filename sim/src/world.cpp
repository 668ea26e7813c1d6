#include "tracetwin/sim/world.hpp"

#include <cstring>
#include <functional>
#include <stdexcept>

#include <mujoco/mujoco.h>

#include "workpiece_file.hpp"

namespace tracetwin::sim {

namespace {
Eigen::Isometry3d pose_from(const mjtNum* pos, const mjtNum* mat) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(pos[0], pos[1], pos[2]);
  T.linear() = Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>>(mat);
  return T;
}
}  // namespace

World::World(const WorldConfig& config) : config_(config) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const WorkpieceParts parts = config.workpiece.empty()
                                  ? WorkpieceParts{empty_mjcf(), empty_mjcf()}
                                  : split_workpiece_file(config.workpiece);
  for (const auto& [name, text] : {std::pair{"workpiece.xml", &parts.body_xml},
                                   std::pair{"workpiece_assets.xml", &parts.top_xml}}) {
    if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(text->size())) != 0)
      throw std::runtime_error("world: cannot stage the workpiece in MuJoCo's virtual file system");
    std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), name)], text->data(), text->size());
  }
  char err[1000] = "";
  model_ = mj_loadXML(config.cell_model.c_str(), vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!model_) {
    throw std::runtime_error("world: cannot load " + config.cell_model + " with workpiece " +
                             config.workpiece + ": " + err);
  }
  data_ = mj_makeData(model_);
  const int key = mj_name2id(model_, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(model_, data_, key);
  mj_forward(model_, data_);
  if (!config.keep_model_work_pose) set_mocap_pose(body_id("work"), config.T_world_work);
}

World::~World() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

double World::time() const {
  return data_->time;
}
double World::timestep() const {
  return model_->opt.timestep;
}

void World::step() {
  mj_step1(model_, data_);
  for (auto& h : hooks_) h(*this);
  mj_step2(model_, data_);
}

void World::advance_to(double t) {
  // Half a step of slack so that t = n·dt lands on step n despite round-off.
  while (data_->time < t - 0.5 * model_->opt.timestep) step();
}

void World::forward() {
  mj_forward(model_, data_);
}

std::mt19937_64 World::rng(const std::string& stream) const {
  std::seed_seq seq{static_cast<std::uint32_t>(config_.seed),
                    static_cast<std::uint32_t>(config_.seed >> 32),
                    static_cast<std::uint32_t>(std::hash<std::string>{}(stream))};
  return std::mt19937_64(seq);
}

namespace {
int find(const mjModel* m, int type, const std::string& name, const char* what,
         const std::string& file) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::invalid_argument(file + ": the model has no " + what + " '" + name + "'");
  return id;
}
}  // namespace

int World::body_id(const std::string& n) const {
  return find(model_, mjOBJ_BODY, n, "body", config_.cell_model);
}
int World::site_id(const std::string& n) const {
  return find(model_, mjOBJ_SITE, n, "site", config_.cell_model);
}
int World::geom_id(const std::string& n) const {
  return find(model_, mjOBJ_GEOM, n, "geom", config_.cell_model);
}
int World::camera_id(const std::string& n) const {
  return find(model_, mjOBJ_CAMERA, n, "camera", config_.cell_model);
}
int World::joint_id(const std::string& n) const {
  return find(model_, mjOBJ_JOINT, n, "joint", config_.cell_model);
}
int World::actuator_id(const std::string& n) const {
  return find(model_, mjOBJ_ACTUATOR, n, "actuator", config_.cell_model);
}

Eigen::Vector3d World::site_offset(int s) const {
  return {model_->site_pos[3 * s], model_->site_pos[3 * s + 1], model_->site_pos[3 * s + 2]};
}
void World::set_site_offset(int s, const Eigen::Vector3d& p) {
  for (int a = 0; a < 3; ++a) model_->site_pos[3 * s + a] = p[a];
  mj_kinematics(model_, data_);
}

namespace {
// MuJoCo cameras look along -z with y up; hal's optical frame has y down, z forward.
const Eigen::Matrix3d kMujocoToOptical = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
}  // namespace

Eigen::Isometry3d World::camera_offset(int c) const {
  const mjtNum* q = model_->cam_quat + 4 * c;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix() * kMujocoToOptical;
  T.translation() = Eigen::Vector3d(model_->cam_pos[3 * c], model_->cam_pos[3 * c + 1],
                                    model_->cam_pos[3 * c + 2]);
  return T;
}
void World::set_camera_offset(int c, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(Eigen::Matrix3d(T.linear() * kMujocoToOptical));
  for (int a = 0; a < 3; ++a) model_->cam_pos[3 * c + a] = T.translation()[a];
  mjtNum* mq = model_->cam_quat + 4 * c;
  mq[0] = q.w(), mq[1] = q.x(), mq[2] = q.y(), mq[3] = q.z();
  mj_kinematics(model_, data_);
  mj_camlight(model_, data_);
}

Eigen::Isometry3d World::site_pose(int s) const {
  return pose_from(data_->site_xpos + 3 * s, data_->site_xmat + 9 * s);
}
Eigen::Isometry3d World::body_pose(int b) const {
  return pose_from(data_->xpos + 3 * b, data_->xmat + 9 * b);
}
Eigen::Isometry3d World::geom_pose(int g) const {
  return pose_from(data_->geom_xpos + 3 * g, data_->geom_xmat + 9 * g);
}
Eigen::Isometry3d World::camera_pose(int c) const {
  Eigen::Isometry3d T = pose_from(data_->cam_xpos + 3 * c, data_->cam_xmat + 9 * c);
  // MuJoCo cameras: x right, y up, looking along -z. hal: x right, y down, z forward.
  T.linear() = T.linear() * kMujocoToOptical;
  return T;
}
Eigen::Isometry3d World::T_world_tracker() const {
  return site_pose(site_id("tracker_frame"));
}

double World::ray(const Eigen::Vector3d& from, const Eigen::Vector3d& dir) const {
  const Eigen::Vector3d u = dir.normalized();
  int geom = -1;
  return mj_ray(model_, data_, from.data(), u.data(), nullptr, 1, -1, &geom);
}

void World::set_mocap_pose(int body, const Eigen::Isometry3d& T) {
  const int mocap = model_->body_mocapid[body];
  if (mocap < 0) {
    throw std::invalid_argument(config_.cell_model + ": body " + std::to_string(body) +
                                " is not a mocap body");
  }
  const Eigen::Quaterniond q(T.linear());
  for (int k = 0; k < 3; ++k) data_->mocap_pos[3 * mocap + k] = T.translation()[k];
  data_->mocap_quat[4 * mocap + 0] = q.w();
  data_->mocap_quat[4 * mocap + 1] = q.x();
  data_->mocap_quat[4 * mocap + 2] = q.y();
  data_->mocap_quat[4 * mocap + 3] = q.z();
  mj_forward(model_, data_);
}

}  // namespace tracetwin::sim
