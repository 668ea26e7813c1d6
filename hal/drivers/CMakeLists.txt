# tracetwin_drivers: the real devices behind the hal interfaces (NatNet, libfreenect, MotoROS)
# and the protocol pieces their emulators share. No simulator in here.
add_library(tracetwin_drivers
  src/natnet.cpp
  src/natnet_protocol.cpp
  src/freenect.cpp
  src/motoros.cpp
  src/net.cpp
  src/register.cpp
  src/replay.cpp
  src/simple_message.cpp
)
target_include_directories(tracetwin_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# zlib (Debian: zlib1g-dev): the recordings' per-event CRC-32.
find_package(ZLIB REQUIRED)
target_link_libraries(tracetwin_drivers PUBLIC tracetwin_hal PRIVATE tracetwin_warnings ZLIB::ZLIB)
# libfreenect (Debian: libfreenect-dev); at run time the real library, or fakenect's through
# LD_LIBRARY_PATH. Its header only in freenect.cpp.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
target_link_libraries(tracetwin_drivers PRIVATE PkgConfig::FREENECT)
