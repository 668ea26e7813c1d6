# tracetwin_sim: the MuJoCo world and the simulated devices (implements hal/ interfaces).
# MuJoCo and EGL headers are private to this library's .cpp files.

add_library(tracetwin_sim
  src/depth_renderer.cpp
  src/devices.cpp
  src/ground_truth.cpp
  src/mixed_tracker.cpp
  src/operator.cpp
  src/robot_survey.cpp
  src/scene_geometry.cpp
  src/sim_kinect.cpp
  src/sim_robot.cpp
  src/sim_tracker.cpp
  src/workpiece_file.cpp
  src/world.cpp
)
target_include_directories(tracetwin_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# OpenMP: the Kinect model's per-row passes on both cores (each pixel's result at its index; the
# random draws stay in one stream, in pixel order).
find_package(OpenMP REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)
target_link_libraries(tracetwin_sim
  PUBLIC tracetwin_hal
  PRIVATE mujoco::mujoco OpenGL::EGL OpenGL::OpenGL OpenMP::OpenMP_CXX PkgConfig::TINYXML2
          tracetwin_warnings)
