// Headless depth rendering of a MuJoCo scene: an EGL context without a display (EGL device
// platform, falling back to Mesa's surfaceless platform), a MuJoCo offscreen context on it,
// and depth read back and linearised to metres along the camera's optical axis.
// MuJoCo and EGL headers stay inside depth_renderer.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

struct mjModel_;
struct mjData_;

namespace tracetwin::sim {

/// A current OpenGL context with no window and no display server.
class HeadlessGlContext {
 public:
  HeadlessGlContext();  ///< throws std::runtime_error saying which EGL step failed
  ~HeadlessGlContext();
  HeadlessGlContext(const HeadlessGlContext&) = delete;
  HeadlessGlContext& operator=(const HeadlessGlContext&) = delete;

  /// "device" (EGL_EXT_platform_device) or "surfaceless" (EGL_MESA_platform_surfaceless).
  const std::string& platform() const;
  /// GL_RENDERER of the context, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& renderer() const;
  void make_current();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A depth image: row 0 at the top, z-depth in metres; +infinity where the ray meets nothing
/// before the far clipping plane.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;
  float at(int u, int v) const { return depth_m[static_cast<std::size_t>(v) * width + u]; }
};

/// Pinhole intrinsics MuJoCo uses for a camera with vertical field of view `fovy_deg` rendered
/// at width x height: square pixels, principal point at the image centre.
struct RenderIntrinsics {
  double fx, fy, cx, cy;
};
RenderIntrinsics render_intrinsics(double fovy_deg, int width, int height);

class DepthRenderer {
 public:
  /// Creates the GL context and MuJoCo's offscreen context for model `m`. The model's
  /// offscreen buffer (<visual><global offwidth offheight>) must be at least width x height;
  /// otherwise std::invalid_argument says so.
  DepthRenderer(const mjModel_* m, int width, int height);
  ~DepthRenderer();
  DepthRenderer(const DepthRenderer&) = delete;
  DepthRenderer& operator=(const DepthRenderer&) = delete;

  /// Renders the depth seen by the model camera `camera_id` in state `d` (mj_forward or a
  /// step must have run so the camera pose is current).
  DepthImage render(mjData_* d, int camera_id);
  /// Renders from an arbitrary pose T_world_cam (camera frame x right, y down, z forward, as
  /// for hal::CameraIntrinsics) with vertical field of view fovy_deg. Used for a second
  /// viewpoint such as a structured-light projector.
  DepthImage render_from(mjData_* d, const Eigen::Isometry3d& T_world_cam, double fovy_deg);
  /// The same with pinhole intrinsics (pixel centres at integers). MuJoCo renders square
  /// pixels, so fx = fy; the principal point may be off centre.
  DepthImage render_from(mjData_* d, const Eigen::Isometry3d& T_world_cam, double f_px, double cx,
                         double cy);

  const HeadlessGlContext& context() const;
  int width() const;
  int height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tracetwin::sim
