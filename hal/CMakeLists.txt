add_library(qarm_hal src/joint_hardware.cpp src/timed_hardware.cpp src/qflex_protocol.cpp src/usb_transport.cpp src/qflex_driver.cpp
  src/libusb_transport.cpp src/hil_library.cpp src/hil_driver.cpp)
add_library(qarm::hal ALIAS qarm_hal)
target_include_directories(qarm_hal PUBLIC include PRIVATE src)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
target_link_libraries(qarm_hal PUBLIC qarm::controller PRIVATE PkgConfig::LIBUSB ${CMAKE_DL_LIBS})
qarm_set_warnings(qarm_hal)
