# The tracetwin command line, and the benchmarks.
add_executable(tracetwin
  src/main.cpp
  src/probe.cpp
  src/wiring.cpp
)
target_link_libraries(tracetwin PRIVATE tracetwin_core tracetwin_sim tracetwin_hal
                                        tracetwin_warnings)
target_compile_definitions(tracetwin PRIVATE
  TRACETWIN_VERSION="${PROJECT_VERSION}"
  TRACETWIN_DEFAULT_SCENARIO="scenarios/default.yaml")

if(TRACETWIN_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
