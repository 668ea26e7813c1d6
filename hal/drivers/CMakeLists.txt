# tracetwin_drivers: the real devices behind the hal interfaces (NatNet, libfreenect, MotoROS)
# and the protocol pieces their emulators share. No simulator in here.
add_library(tracetwin_drivers
  src/natnet.cpp
  src/natnet_protocol.cpp
  src/motoros.cpp
  src/net.cpp
  src/simple_message.cpp
)
target_include_directories(tracetwin_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tracetwin_drivers PUBLIC tracetwin_hal PRIVATE tracetwin_warnings)
