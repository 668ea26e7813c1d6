# tracetwin_hal: device interfaces, plain data, config reading, the device registry.
# Light on purpose: Eigen and the standard library in its headers, yaml-cpp only inside.
add_library(tracetwin_hal
  src/config.cpp
  src/kinematics.cpp
  src/motion.cpp
  src/registry.cpp
  src/rigid_fit.cpp
  src/scenario.cpp
  src/types.cpp
)
target_include_directories(tracetwin_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tracetwin_hal
  PUBLIC Eigen3::Eigen
  PRIVATE yaml-cpp tracetwin_warnings)
add_subdirectory(drivers)
