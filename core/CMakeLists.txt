# tracetwin_core: the pipeline. Sees devices only through hal/; never MuJoCo, EGL, sim/.
add_library(tracetwin_core
  src/calibration.cpp
  src/cell_calibration.cpp
  src/cloud.cpp
  src/target_frames.cpp
  src/execution.cpp
  src/robot_calibration.cpp
  src/program.cpp
  src/correction.cpp
  src/face_boundary.cpp
  src/geometry.cpp
  src/hand_eye.cpp
  src/kalman.cpp
  src/params.cpp
  src/path.cpp
  src/path_ends.cpp
  src/pipeline.cpp
  src/pipeline_setup.cpp
  src/reconstruction.cpp
  src/registration.cpp
  src/fusion.cpp
  src/scanning.cpp
  src/segmentation.cpp
)
target_include_directories(tracetwin_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# PCL only inside cloud.cpp (its headers are heavy): linked privately, through pkg-config.
# (PCLConfig.cmake drags in Debian's VTK config, which fails on an MPI target it never finds;
# the modules used here need no VTK.)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCL REQUIRED IMPORTED_TARGET pcl_common pcl_kdtree pcl_search pcl_filters
                  pcl_surface)
# OpenMP (GCC's libgomp, which PCL's FLANN already loads): per-point loops of the cloud stages on
# both cores, each point's result stored at its index, so the output does not depend on the
# threads' schedule.
find_package(OpenMP REQUIRED)
target_link_libraries(tracetwin_core PUBLIC tracetwin_hal
                      PRIVATE PkgConfig::PCL OpenMP::OpenMP_CXX tracetwin_warnings)
