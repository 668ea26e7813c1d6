# Fuzz targets for the decoders and loaders that read what the project did not write: the
# NatNet and simple_message wire formats, recordings and scenario files. Built with
# AddressSanitizer and UBSan; the sources they test are compiled into them with the same flags.
option(TRACETWIN_LIBFUZZER "Build the fuzz targets for libFuzzer (clang only)" OFF)
set(_san -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
if(TRACETWIN_LIBFUZZER)
  list(APPEND _san -fsanitize=fuzzer)
endif()
set(_src ${PROJECT_SOURCE_DIR})
find_package(ZLIB REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
function(tracetwin_fuzz_target name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_include_directories(${name} PRIVATE ${_src}/hal/include ${_src}/hal/drivers/include
                                             ${_src}/core/include)
  if(TRACETWIN_LIBFUZZER)
    target_compile_definitions(${name} PRIVATE TRACETWIN_LIBFUZZER)
  endif()
  target_compile_options(${name} PRIVATE ${_san} -O1 -g)
  target_link_options(${name} PRIVATE ${_san})
  target_link_libraries(${name} PRIVATE Eigen3::Eigen tracetwin_warnings)
endfunction()

tracetwin_fuzz_target(fuzz_natnet ${_src}/hal/drivers/src/natnet_protocol.cpp)
tracetwin_fuzz_target(fuzz_simple_message ${_src}/hal/drivers/src/simple_message.cpp)
tracetwin_fuzz_target(fuzz_recording ${_src}/hal/drivers/src/replay.cpp
                      ${_src}/hal/src/types.cpp)
target_link_libraries(fuzz_recording PRIVATE ZLIB::ZLIB)
tracetwin_fuzz_target(fuzz_scenario ${_src}/hal/src/config.cpp ${_src}/hal/src/scenario.cpp
                      ${_src}/core/src/params.cpp)
target_link_libraries(fuzz_scenario PRIVATE yaml-cpp)
