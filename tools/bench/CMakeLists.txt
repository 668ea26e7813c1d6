# Google Benchmark targets: built with the tree, not run by CI.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE tracetwin_sim mujoco::mujoco benchmark::benchmark
                                           tracetwin_warnings)
target_compile_definitions(bench_render PRIVATE
  TRACETWIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")

add_executable(bench_path bench_path.cpp)
target_link_libraries(bench_path PRIVATE tracetwin_core benchmark::benchmark tracetwin_warnings)

add_executable(bench_robot bench_robot.cpp)
target_link_libraries(bench_robot PRIVATE tracetwin_sim benchmark::benchmark tracetwin_warnings)
target_compile_definitions(bench_robot PRIVATE TRACETWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_kinect bench_kinect.cpp)
target_link_libraries(bench_kinect PRIVATE tracetwin_sim benchmark::benchmark tracetwin_warnings)
target_compile_definitions(bench_kinect PRIVATE TRACETWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_tracker bench_tracker.cpp)
target_link_libraries(bench_tracker PRIVATE tracetwin_sim benchmark::benchmark tracetwin_warnings)
target_compile_definitions(bench_tracker PRIVATE TRACETWIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_cloud bench_cloud.cpp)
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED)
pkg_check_modules(BENCH_PCL REQUIRED IMPORTED_TARGET pcl_common pcl_kdtree)
target_include_directories(bench_cloud PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_link_libraries(bench_cloud PRIVATE tracetwin_core benchmark::benchmark tracetwin_warnings
                                          PkgConfig::BENCH_PCL OpenMP::OpenMP_CXX)
