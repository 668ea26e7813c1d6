# The tracetwin command line (a library, so its pieces are testable), and the benchmarks.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)         # sweep results (tools/bootstrap: libsqlite3-dev)
find_package(nlohmann_json REQUIRED)   # reading report.json in sweeps (nlohmann-json3-dev)
find_package(CLI11 CONFIG REQUIRED)    # the command line (libcli11-dev)
find_package(PkgConfig REQUIRED)
pkg_check_modules(NLOPT_CXX REQUIRED IMPORTED_TARGET nlopt_cxx)  # tune (libnlopt-cxx-dev)

# plotly.js, inlined into every report.html and sweep page: npm's minified bundle of the traces
# they draw (scatter, scatter3d: plotly.js-gl3d-dist-min, 1.7 MB against the full library's
# 8.7 MB), in tools/ui/node_modules as tools/bootstrap installs it.
find_file(TRACETWIN_PLOTLY_MIN_JS plotly-gl3d.min.js
          PATHS ${CMAKE_CURRENT_SOURCE_DIR}/ui/node_modules/plotly.js-gl3d-dist-min NO_DEFAULT_PATH)
if(NOT TRACETWIN_PLOTLY_MIN_JS)
  message(FATAL_ERROR "plotly-gl3d.min.js not found in tools/ui/node_modules: run tools/bootstrap")
endif()

# tracetwin ui: Boost.Beast (header-only, Debian's libboost-dev) and the front end in tools/ui,
# its npm packages (three.js) installed by tools/bootstrap, copied into the build's ui/ folder.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
set(TRACETWIN_UI_SRC ${CMAKE_CURRENT_SOURCE_DIR}/ui)
set(TRACETWIN_UI_DIR ${CMAKE_BINARY_DIR}/ui)
foreach(f three.module.js three.core.js)
  if(NOT EXISTS ${TRACETWIN_UI_SRC}/node_modules/three/build/${f})
    message(FATAL_ERROR "three.js (${f}) not in tools/ui/node_modules: run tools/bootstrap")
  endif()
  configure_file(${TRACETWIN_UI_SRC}/node_modules/three/build/${f} ${TRACETWIN_UI_DIR}/lib/${f} COPYONLY)
endforeach()
configure_file(${TRACETWIN_UI_SRC}/node_modules/three/examples/jsm/controls/OrbitControls.js
               ${TRACETWIN_UI_DIR}/lib/OrbitControls.js COPYONLY)
foreach(f index.html app.js style.css)
  configure_file(${TRACETWIN_UI_SRC}/${f} ${TRACETWIN_UI_DIR}/${f} COPYONLY)
endforeach()

add_library(tracetwin_cli STATIC
  src/evaluate.cpp
  src/json_text.cpp
  src/parameters.cpp
  src/report_json.cpp
  src/report_html.cpp
  src/run.cpp
  src/output_folder.cpp
  src/recording.cpp
  src/images.cpp
  src/probe.cpp
  src/probe_devices.cpp
  src/wiring.cpp
  src/emulators.cpp
  src/dump.cpp
  src/sweep_spec.cpp
  src/sweep_db.cpp
  src/sweep.cpp
  src/sweep_report.cpp
  src/tune.cpp
  src/training_score.cpp
  src/live_coach.cpp
  src/ui_server.cpp
  src/ui.cpp
  src/generate.cpp
  src/task_reach.cpp
)
target_include_directories(tracetwin_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(tracetwin_cli PRIVATE TRACETWIN_PLOTLY_JS="${TRACETWIN_PLOTLY_MIN_JS}"
                           TRACETWIN_VERSION="${PROJECT_VERSION}"
                           TRACETWIN_UI_DIR="${TRACETWIN_UI_DIR}")
target_link_libraries(tracetwin_cli
  PUBLIC tracetwin_core tracetwin_sim tracetwin_drivers tracetwin_hal nlohmann_json::nlohmann_json
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs ZLIB::ZLIB SQLite::SQLite3
          PkgConfig::NLOPT_CXX Boost::headers Threads::Threads yaml-cpp
          tracetwin_warnings)

add_executable(tracetwin src/main.cpp)
# The parameter reference, written from the code with every build (docs/parameters.md is its
# committed copy; CTest params_doc_is_current compares the two).
add_custom_command(TARGET tracetwin POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/docs
  COMMAND tracetwin params --markdown --out ${CMAKE_BINARY_DIR}/docs/parameters.md
  VERBATIM)
target_link_libraries(tracetwin PRIVATE tracetwin_cli CLI11::CLI11 tracetwin_warnings)
target_compile_definitions(tracetwin PRIVATE
  TRACETWIN_VERSION="${PROJECT_VERSION}"
  TRACETWIN_DEFAULT_SCENARIO="scenarios/default.yaml")

add_subdirectory(fuzz)

if(TRACETWIN_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
