cmake_minimum_required(VERSION 3.25)
project(qarmd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries are linked into a shared library too (tests/fake_hil's fake HIL SDK).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(QARM_SANITIZE "" CACHE STRING
    "address (or ON): AddressSanitizer + UndefinedBehaviorSanitizer; thread: ThreadSanitizer; empty: none")
option(QARM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(QARM_WERROR "Treat compiler warnings as errors" OFF)
option(QARM_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
# The test sources and the executables' main files (argument parsing and dispatch) are
# compiled for compile time, not run time: GoogleTest's assertions and CLI11 cost far more to
# optimise than they gain (a test file: 26 s at -O3, 17 s at -O1; 87 s and 25 s under ASan at
# -O3 and -O0). The libraries, where every test and run spends its time, keep the build type's.
set(QARM_FRONT_END_OPTIMIZATION "-O1" CACHE STRING
    "Optimisation of the test sources and of the executables' main files (not of the libraries)")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(QarmWarnings)

if(QARM_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(QARM_SANITIZE)
  # UBSan's checks but four whose instrumentation of every access nearly doubles the compile
  # and which are caught otherwise: null (a null access is ASan's SEGV report), object-size
  # (ASan's bounds), alignment and vptr (kept in scripts/test/fuzz.sh's full -fsanitize=undefined on
  # the parsers, where hostile bytes arrive).
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null,object-size,vptr
                      -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(orocos_kdl 1.5 REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Debian's orocos_kdl config exports include dirs and a library name, not an imported target.
add_library(qarm_kdl INTERFACE)
target_include_directories(qarm_kdl SYSTEM INTERFACE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(qarm_kdl INTERFACE ${orocos_kdl_LIBRARIES})

add_subdirectory(controller)
add_subdirectory(hal)
add_subdirectory(sim_backend)
add_subdirectory(config)
add_subdirectory(daemon)

if(QARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(QARM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Installation: binaries, the robot-PC configuration as /etc/qarmd (conffiles in the .deb),
# the systemd unit, the udev rule, sysusers and tmpfiles snippets, the docs.
include(GNUInstallDirs)
install(TARGETS qarmd qarmctl qarm-sim qarm-sweep qarm-model RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES config/qarmd_hw.yaml DESTINATION /etc/qarmd RENAME qarmd.yaml)
install(FILES config/qarmd_hil.yaml DESTINATION /etc/qarmd)  # a stock QArm: copy over qarmd.yaml
install(DIRECTORY config/robots config/gains config/trajectories DESTINATION /etc/qarmd)
# The setpoint stream's clients (docs/streaming.md): the header-only C++ client, the Python
# module (standard library only) and an example in each.
install(DIRECTORY daemon/stream/include/qarm/stream DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/qarm)
install(FILES daemon/protocol/python/qarm_stream.py DESTINATION lib/python3/dist-packages)
install(FILES daemon/protocol/examples/stream_circle.cpp DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
install(PROGRAMS daemon/protocol/examples/stream_circle.py DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
install(FILES systemd/qarmd.service DESTINATION lib/systemd/system)
install(FILES systemd/70-qarm.rules DESTINATION lib/udev/rules.d)
install(FILES systemd/qarmd.sysusers DESTINATION lib/sysusers.d RENAME qarmd.conf)
install(FILES systemd/qarmd.tmpfiles DESTINATION lib/tmpfiles.d RENAME qarmd.conf)
# The README and every page it links to (its figures stay in the source tree).
install(FILES README.md docs/daemon.md docs/commands.md docs/configuration.md docs/usb_protocol.md docs/control.md
        docs/hardware.md docs/streaming.md docs/operation.md docs/security.md docs/results.md docs/testing.md
        docs/development.md docs/reliability.md docs/performance.md docs/reproduction.md docs/robustness.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

# cpack -G DEB: the robot-PC package. Everything under /etc is a conffile, so a local edit of
# the configuration survives an upgrade.
file(GLOB_RECURSE QARM_ETC_FILES RELATIVE ${PROJECT_SOURCE_DIR}/config
     ${PROJECT_SOURCE_DIR}/config/robots/*.yaml ${PROJECT_SOURCE_DIR}/config/gains/*.yaml)
set(QARM_CONFFILES "/etc/qarmd/qarmd.yaml\n")
foreach(f IN LISTS QARM_ETC_FILES)
  string(APPEND QARM_CONFFILES "/etc/qarmd/${f}\n")
endforeach()
file(WRITE ${PROJECT_BINARY_DIR}/debian/conffiles "${QARM_CONFFILES}")
configure_file(cmake/debian-postinst.in ${PROJECT_BINARY_DIR}/debian/postinst @ONLY
               FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME qarmd)
set(CPACK_PACKAGE_CONTACT "qarmd maintainers <qarmd@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Real-time adaptive prescribed performance control daemon for the Quanser QArm")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_BINARY_DIR}/debian/conffiles ${PROJECT_BINARY_DIR}/debian/postinst)
include(CPack)
