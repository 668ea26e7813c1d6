# The tracetwin command line (a library, so its pieces are testable), and the benchmarks.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(tracetwin_cli STATIC
  src/images.cpp
  src/probe.cpp
  src/wiring.cpp
)
target_include_directories(tracetwin_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tracetwin_cli
  PUBLIC tracetwin_core tracetwin_sim tracetwin_hal
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs tracetwin_warnings)

add_executable(tracetwin src/main.cpp)
target_link_libraries(tracetwin PRIVATE tracetwin_cli tracetwin_warnings)
target_compile_definitions(tracetwin PRIVATE
  TRACETWIN_VERSION="${PROJECT_VERSION}"
  TRACETWIN_DEFAULT_SCENARIO="scenarios/default.yaml")

if(TRACETWIN_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
