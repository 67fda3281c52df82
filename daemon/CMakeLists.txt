# daemon/: one library a subfolder, dependencies pointing one way (docs/daemon.md, Layout):
#   stream, telemetry <- loop <- setup (with config), backends (with config, sim_backend, hal)
#   loop, setup, backends <- offline;  loop, setup, telemetry, protocol <- service
#   apps: the five executables, each linking only what it runs.
find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# One library of the daemon: public headers in NAME/include, private ones beside its sources.
function(qarm_daemon_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(qarm_${name} ${ARG_SOURCES})
  add_library(qarm::${name} ALIAS qarm_${name})
  target_include_directories(qarm_${name} PUBLIC include PRIVATE src)
  target_link_libraries(qarm_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  qarm_set_warnings(qarm_${name})
endfunction()

add_subdirectory(stream)
add_subdirectory(telemetry)
add_subdirectory(loop)
add_subdirectory(setup)
add_subdirectory(backends)
add_subdirectory(offline)
add_subdirectory(protocol)
add_subdirectory(service)
add_subdirectory(apps)

# Everything above, for the tests and benchmarks.
add_library(qarm_daemon INTERFACE)
add_library(qarm::daemon ALIAS qarm_daemon)
target_link_libraries(qarm_daemon INTERFACE qarm::telemetry qarm::loop qarm::setup qarm::backends qarm::offline
                                            qarm::protocol qarm::service qarm::apps)
