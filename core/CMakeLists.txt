# tracetwin_core: the pipeline. Sees devices only through hal/; never MuJoCo, EGL, sim/.
add_library(tracetwin_core
  src/calibration.cpp
  src/execution.cpp
  src/geometry.cpp
  src/kalman.cpp
  src/params.cpp
  src/path.cpp
  src/reconstruction.cpp
  src/segmentation.cpp
)
target_include_directories(tracetwin_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tracetwin_core PUBLIC tracetwin_hal PRIVATE tracetwin_warnings)
