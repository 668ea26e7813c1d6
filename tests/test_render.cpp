// Headless depth rendering through EGL: a plane and a box seen from cameras at known poses;
// the linearised depth is checked against the analytic ray intersection.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <mujoco/mujoco.h>

#include "tracetwin/sim/depth_renderer.hpp"

using tracetwin::sim::DepthRenderer;

namespace {
struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char err[1000] = "";
    const std::string path = std::string(TRACETWIN_TEST_DATA) + "/plane_box.xml";
    model.reset(mj_loadXML(path.c_str(), nullptr, err, sizeof(err)));
    ASSERT_TRUE(model) << err;
    data.reset(mj_makeData(model.get()));
    mj_forward(model.get(), data.get());
    renderer = std::make_unique<DepthRenderer>(model.get(), 640, 480);
  }

  // Camera pose from MuJoCo: camera frame x right, y up, looking along -z.
  void camera_pose(int cam, Eigen::Vector3d& pos, Eigen::Matrix3d& R) const {
    pos = Eigen::Map<const Eigen::Vector3d>(data->cam_xpos + 3 * cam);
    R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(data->cam_xmat + 9 * cam);
  }

  // Analytic z-depth at pixel (u, v) for the scene's floor (z = 0) and box top (z = 0.1,
  // |x - 0.25| <= 0.1, |y| <= 0.1); returns infinity if the ray hits neither in front.
  double analytic_depth(int cam, int u, int v) const {
    Eigen::Vector3d pos;
    Eigen::Matrix3d R;
    camera_pose(cam, pos, R);
    const auto k = tracetwin::sim::render_intrinsics(model->cam_fovy[cam], 640, 480);
    // Image u right, v down; camera y up, -z forward. Unit step along the optical axis.
    const Eigen::Vector3d dcam((u - k.cx) / k.fx, -(v - k.cy) / k.fy, -1.0);
    const Eigen::Vector3d dw = R * dcam;
    double best = std::numeric_limits<double>::infinity();
    auto plane = [&](double h, bool box_only) {
      if (std::abs(dw.z()) < 1e-12) return;
      const double t = (h - pos.z()) / dw.z();
      if (t <= 0) return;
      const Eigen::Vector3d p = pos + t * dw;
      if (box_only && (std::abs(p.x() - 0.25) > 0.1 || std::abs(p.y()) > 0.1)) return;
      best = std::min(best, t);
    };
    plane(0.0, false);
    plane(0.1, true);
    return best;  // t is the z-depth because dcam has unit length along the axis
  }

  std::unique_ptr<mjModel, ModelDeleter> model;
  std::unique_ptr<mjData, DataDeleter> data;
  std::unique_ptr<DepthRenderer> renderer;
};
}  // namespace

TEST_F(RenderTest, ContextIsHeadless) {
  const auto& gl = renderer->context();
  EXPECT_TRUE(gl.platform() == "device" || gl.platform() == "surfaceless") << gl.platform();
  EXPECT_FALSE(gl.renderer().empty());
  std::cout << "EGL platform: " << gl.platform() << ", GL_RENDERER: " << gl.renderer() << "\n";
}

TEST_F(RenderTest, DownwardCameraSeesPlaneAndBoxTop) {
  const int cam = mj_name2id(model.get(), mjOBJ_CAMERA, "down");
  ASSERT_GE(cam, 0);
  const auto img = renderer->render(data.get(), cam);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 480);
  // Centre: floor 1.0 m below the camera.
  EXPECT_NEAR(img.at(320, 240), 1.0, 1e-3);
  // The box top (z = 0.1, x in [0.15, 0.35]) at 0.9 m: x = 0.25 lies (0.25/0.9)·f right.
  const auto k = tracetwin::sim::render_intrinsics(45.0, 640, 480);
  const int u_box = static_cast<int>(std::lround(k.cx + 0.25 / 0.9 * k.fx));
  EXPECT_NEAR(img.at(u_box, 240), 0.9, 1e-3);
  // Several pixels against the analytic depth, away from the box outline.
  int checked = 0;
  for (int v = 20; v < 480; v += 55) {
    for (int u = 20; u < 640; u += 60) {
      const double want = analytic_depth(cam, u, v);
      const double want_l = analytic_depth(cam, u - 2, v), want_r = analytic_depth(cam, u + 2, v);
      const double want_t = analytic_depth(cam, u, v - 2), want_b = analytic_depth(cam, u, v + 2);
      if (std::abs(want_l - want) > 1e-3 || std::abs(want_r - want) > 1e-3 ||
          std::abs(want_t - want) > 1e-3 || std::abs(want_b - want) > 1e-3)
        continue;  // on an edge
      EXPECT_NEAR(img.at(u, v), want, 1e-3) << "pixel " << u << "," << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

TEST_F(RenderTest, TiltedCameraDepthVariesAsTheGeometrySays) {
  const int cam = mj_name2id(model.get(), mjOBJ_CAMERA, "tilted");
  ASSERT_GE(cam, 0);
  const auto img = renderer->render(data.get(), cam);
  int checked = 0;
  double max_err = 0.0;
  for (int v = 10; v < 480; v += 47) {
    for (int u = 10; u < 640; u += 53) {
      const double want = analytic_depth(cam, u, v);
      if (!std::isfinite(want)) {
        EXPECT_TRUE(std::isinf(img.at(u, v)) || img.at(u, v) > 9.0);
        continue;
      }
      bool edge = false;
      for (int du = -2; du <= 2; du += 4)
        for (int dv = -2; dv <= 2; dv += 4)
          edge = edge || std::abs(analytic_depth(cam, u + du, v + dv) - want) > 0.01;
      if (edge) continue;
      EXPECT_NEAR(img.at(u, v), want, 1e-3) << "pixel " << u << "," << v;
      max_err = std::max(max_err, std::abs(img.at(u, v) - want));
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  std::cout << "tilted: " << checked << " pixels, max |error| " << max_err * 1e3 << " mm\n";
}

TEST_F(RenderTest, RenderFromPoseMatchesFixedCamera) {
  const int cam = mj_name2id(model.get(), mjOBJ_CAMERA, "tilted");
  Eigen::Vector3d pos;
  Eigen::Matrix3d R;
  camera_pose(cam, pos, R);
  // hal camera frame (x right, y down, z forward) = MuJoCo's with y and z flipped.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = pos;
  T.linear() << R.col(0), -R.col(1), -R.col(2);
  const auto a = renderer->render(data.get(), cam);
  const auto b = renderer->render_from(data.get(), T, model->cam_fovy[cam]);
  double max_diff = 0.0;
  for (std::size_t i = 0; i < a.depth_m.size(); ++i) {
    if (std::isfinite(a.depth_m[i]) && std::isfinite(b.depth_m[i]))
      max_diff = std::max(max_diff, static_cast<double>(std::abs(a.depth_m[i] - b.depth_m[i])));
  }
  EXPECT_LT(max_diff, 1e-3);
}

TEST(DepthRendererErrors, OffscreenBufferTooSmallIsNamed) {
  char err[1000] = "";
  const std::string path = std::string(TRACETWIN_TEST_DATA) + "/plane_box.xml";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  ASSERT_TRUE(m) << err;
  try {
    DepthRenderer r(m, 1280, 1024);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("offwidth"), std::string::npos);
  }
  mj_deleteModel(m);
}
