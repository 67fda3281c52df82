find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_library(qarm_daemon
  src/telemetry.cpp src/closed_loop_simulation.cpp src/sweep.cpp
  src/loop_clock.cpp src/latency_histogram.cpp src/supervisor.cpp src/simulated_backend.cpp
  src/telemetry_channel.cpp src/control_loop.cpp src/telemetry_writer.cpp src/realtime.cpp
  src/logging.cpp src/daemon.cpp src/config_report.cpp src/service_notifier.cpp
  src/command_channel.cpp src/command_protocol.cpp src/command_server.cpp)
add_library(qarm::daemon ALIAS qarm_daemon)
target_include_directories(qarm_daemon PUBLIC include PRIVATE src)
target_link_libraries(qarm_daemon
  PUBLIC qarm::config qarm::sim_backend qarm::hal nlohmann_json::nlohmann_json Boost::headers
         spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD)
qarm_set_warnings(qarm_daemon)

add_executable(qarmd src/qarmd_main.cpp)
target_link_libraries(qarmd PRIVATE qarm::daemon CLI11::CLI11)
target_compile_definitions(qarmd PRIVATE QARM_VERSION="${PROJECT_VERSION}")
qarm_set_warnings(qarmd)

add_executable(qarmctl src/qarmctl_main.cpp)
target_link_libraries(qarmctl PRIVATE qarm::daemon CLI11::CLI11)
target_compile_definitions(qarmctl PRIVATE QARM_VERSION="${PROJECT_VERSION}")
qarm_set_warnings(qarmctl)

add_executable(qarm-sim src/qarm_sim_main.cpp)
target_link_libraries(qarm-sim PRIVATE qarm::daemon CLI11::CLI11)
qarm_set_warnings(qarm-sim)

add_executable(qarm-model src/qarm_model_main.cpp)
target_link_libraries(qarm-model PRIVATE qarm::config qarm::controller CLI11::CLI11 nlohmann_json::nlohmann_json)
target_include_directories(qarm-model PRIVATE include)  # guarded_main.hpp only; it needs none of the daemon library
qarm_set_warnings(qarm-model)

add_executable(qarm-sweep src/qarm_sweep_main.cpp)
target_link_libraries(qarm-sweep PRIVATE qarm::daemon CLI11::CLI11)
qarm_set_warnings(qarm-sweep)
