cmake_minimum_required(VERSION 3.25)
project(tracetwin VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TRACETWIN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TRACETWIN_BUILD_BENCH "Build the Google Benchmark targets in tools/bench" ON)

# Warnings for our own targets only (third-party headers come in as SYSTEM).
add_library(tracetwin_warnings INTERFACE)
target_compile_options(tracetwin_warnings INTERFACE -Wall -Wextra -Wpedantic)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(mujoco REQUIRED)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

# Where the scenario and model folders are, for the executable's defaults and for tests.
set(TRACETWIN_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

add_subdirectory(hal)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(tools)

if(TRACETWIN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
