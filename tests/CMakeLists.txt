find_package(GTest REQUIRED)
include(GoogleTest)

# Test code is compiled for compile time, the product code it drives as the build says
# (QARM_FRONT_END_OPTIMIZATION, CMakeLists.txt). The headers every test file reads are
# precompiled once, in qarm_test_support, and every test executable reuses them; a header is
# precompiled for one code model, so these targets leave it at the compiler's default rather
# than the project's -fPIC (libraries) and -fPIE (executables).
function(qarm_test_compile_settings name)
  target_compile_options(${name} PRIVATE ${QARM_FRONT_END_OPTIMIZATION})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_precompile_headers(${name} REUSE_FROM qarm_test_support)
endfunction()

# One executable per folder of tests; every test case is registered with ctest, and fails
# rather than hangs past 10 minutes.
function(qarm_add_test_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} qarm_test_support GTest::gtest GTest::gtest_main)
  qarm_set_warnings(${name})
  qarm_test_compile_settings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES ENVIRONMENT "QARM_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS ${name} TIMEOUT 600)
endfunction()

add_library(qarm_test_support STATIC support/test_paths.cpp)
target_include_directories(qarm_test_support PUBLIC support daemon/support)
# On the file, not the target: a macro the precompiled header was made with must be defined
# wherever it is used.
set_source_files_properties(support/test_paths.cpp PROPERTIES COMPILE_DEFINITIONS
  "QARM_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";QARM_BINARY_DIR=\"${PROJECT_BINARY_DIR}\"")
target_link_libraries(qarm_test_support PUBLIC GTest::gtest PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(qarm_test_support PRIVATE ${QARM_FRONT_END_OPTIMIZATION})
set_target_properties(qarm_test_support PROPERTIES POSITION_INDEPENDENT_CODE OFF)
qarm_set_warnings(qarm_test_support)  # -Wpedantic changes predefined macros, so the header's flags match
target_precompile_headers(qarm_test_support PRIVATE
  <gtest/gtest.h> <nlohmann/json.hpp> <Eigen/Core>
  <algorithm> <array> <chrono> <cmath> <filesystem> <fstream> <functional> <memory> <optional>
  <sstream> <string> <thread> <vector>)

qarm_add_test_executable(controller_tests
  SOURCES controller/constraining_function_test.cpp controller/performance_envelope_test.cpp
          controller/ppc_terms_test.cpp controller/dynamics_test.cpp
          controller/trajectory_test.cpp controller/ppc_controller_test.cpp
          controller/sampled_law_options_test.cpp controller/baseline_controllers_test.cpp
          controller/velocity_estimator_test.cpp controller/chain_dynamics_test.cpp
          controller/envelope_start_test.cpp
  LIBS qarm::controller qarm::config)
qarm_add_test_executable(hal_tests
  SOURCES hal/qflex_protocol_test.cpp hal/qflex_driver_test.cpp
  LIBS qarm::hal qarm::sim_backend qarm::config)
qarm_add_test_executable(sim_backend_tests
  SOURCES sim_backend/plant_test.cpp sim_backend/momentum_observer_test.cpp
  LIBS qarm::sim_backend qarm::config)
# The fake HIL SDK (libqarm_fake_hil.so) and its suite, which dlopens it by path as the hil
# backend does; it counts allocations in hil_read/hil_write_other where no sanitizer owns malloc.
add_subdirectory(fake_hil)
qarm_add_test_executable(fake_hil_tests
  SOURCES fake_hil/fake_hil_test.cpp fake_hil/fake_hil_fault_test.cpp fake_hil/fake_hil_servo_test.cpp
  LIBS qarm::config ${CMAKE_DL_LIBS})
target_include_directories(fake_hil_tests PRIVATE fake_hil)
target_compile_definitions(fake_hil_tests PRIVATE QARM_FAKE_HIL_LIBRARY="$<TARGET_FILE:qarm_fake_hil>")
add_dependencies(fake_hil_tests qarm_fake_hil)
if(NOT QARM_SANITIZE)
  target_sources(fake_hil_tests PRIVATE support/allocation_counter.cpp)
  target_compile_definitions(fake_hil_tests PRIVATE QARM_FAKE_HIL_COUNTS_ALLOCATIONS)
endif()
# The hil backend on the fake board: its driver, qarmd's loop through it, --check-hardware.
qarm_add_test_executable(hil_tests
  SOURCES hal/hil_driver_test.cpp daemon/backends/hil_daemon_test.cpp
  LIBS qarm::daemon ${CMAKE_DL_LIBS})
target_include_directories(hil_tests PRIVATE fake_hil)
target_compile_definitions(hil_tests PRIVATE QARM_FAKE_HIL_LIBRARY="$<TARGET_FILE:qarm_fake_hil>")
add_dependencies(hil_tests qarm_fake_hil qarmd)
qarm_add_test_executable(config_tests
  SOURCES config/robot_loader_test.cpp config/robot_values_test.cpp config/gains_loader_test.cpp
          config/scenario_loader_test.cpp config/scenario_values_test.cpp
          config/law_options_test.cpp config/estimator_options_test.cpp config/daemon_config_test.cpp
          config/configuration_docs_test.cpp config/client_file_test.cpp
  LIBS qarm::config)
qarm_add_test_executable(daemon_tests
  SOURCES daemon/offline/closed_loop_test.cpp daemon/offline/qarm_sim_cli_test.cpp daemon/offline/sweep_test.cpp
          daemon/offline/grid_test.cpp daemon/telemetry/telemetry_test.cpp daemon/apps/guarded_main_test.cpp
          daemon/layering_test.cpp daemon/setup/loop_setup_test.cpp daemon/loop/loop_parts_test.cpp
          daemon/backends/simulated_backend_test.cpp daemon/loop/motor_heat_test.cpp
  LIBS qarm::daemon)
add_dependencies(daemon_tests qarm-sim qarm-model qarm-sweep)
# Runs a command under the seccomp part of a unit's sandbox, without systemd (daemon/service/sandbox_test.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SECCOMP REQUIRED IMPORTED_TARGET libseccomp)
add_executable(qarm-sandbox-exec support/sandbox_exec.cpp)
target_link_libraries(qarm-sandbox-exec PRIVATE PkgConfig::SECCOMP)
qarm_set_warnings(qarm-sandbox-exec)

qarm_add_test_executable(qarmd_tests
  SOURCES daemon/loop/supervisor_test.cpp daemon/loop/latency_histogram_test.cpp daemon/loop/cycle_timer_test.cpp
          daemon/loop/command_channel_test.cpp daemon/protocol/command_protocol_test.cpp
          daemon/telemetry/reason_test.cpp daemon/service/qarmd_test.cpp daemon/service/systemd_test.cpp
          daemon/service/command_socket_test.cpp daemon/service/motion_commands_test.cpp
          daemon/service/collision_reflex_test.cpp
          daemon/service/command_surface_test.cpp daemon/service/fault_matrix_test.cpp
          daemon/service/sandbox_test.cpp daemon/service/stream_test.cpp daemon/apps/qarmd_cli_test.cpp
          daemon/apps/install_test.cpp daemon/apps/live_plot_test.cpp
  LIBS qarm::daemon)
# The service's private parts with tests of their own (the file loader, the log's escaping).
target_include_directories(qarmd_tests PRIVATE fake_hil ${PROJECT_SOURCE_DIR}/daemon/service/src)
target_compile_definitions(qarmd_tests PRIVATE QARM_FAKE_HIL_LIBRARY="$<TARGET_FILE:qarm_fake_hil>")
add_dependencies(qarmd_tests qarm_fake_hil)
add_dependencies(qarmd_tests qarmd qarmctl qarm-sandbox-exec qarm-stream-circle-example)

# Interposes malloc to count allocations, so it gets a process of its own; the sanitizers
# interpose malloc themselves, so under them the count is not taken.
if(NOT QARM_SANITIZE)
  qarm_add_test_executable(allocation_tests
    SOURCES support/allocation_counter.cpp daemon/loop/allocation_test.cpp
    LIBS qarm::daemon)
  target_include_directories(allocation_tests PRIVATE fake_hil)
  target_compile_definitions(allocation_tests PRIVATE QARM_FAKE_HIL_LIBRARY="$<TARGET_FILE:qarm_fake_hil>")
  add_dependencies(allocation_tests qarm_fake_hil)
endif()

# Google Benchmark: what one cycle's pieces cost (docs/performance.md). Not a test: run it by
# hand, on the Release build (a sanitizer build's figures would mean nothing).
if(NOT QARM_SANITIZE)
  find_package(benchmark REQUIRED)
  add_executable(qarm-benchmarks benchmarks/qarm_benchmarks.cpp)
  target_link_libraries(qarm-benchmarks PRIVATE qarm::daemon qarm_test_support benchmark::benchmark)
  qarm_set_warnings(qarm-benchmarks)
endif()

# The libusb code path against the device emulator, through a umockdev testbed; the tests run
# under umockdev-wrapper, which preloads umockdev into the test process.
find_package(PkgConfig REQUIRED)
pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)  # called by run_under_umockdev.sh
add_executable(usb_umockdev_tests hal/usb_umockdev_test.cpp)
target_link_libraries(usb_umockdev_tests PRIVATE qarm::daemon qarm_test_support PkgConfig::UMOCKDEV
                      GTest::gtest GTest::gtest_main)
qarm_set_warnings(usb_umockdev_tests)
qarm_test_compile_settings(usb_umockdev_tests)
set_target_properties(usb_umockdev_tests PROPERTIES CROSSCOMPILING_EMULATOR
                      ${CMAKE_CURRENT_SOURCE_DIR}/hal/run_under_umockdev.sh)
gtest_discover_tests(usb_umockdev_tests DISCOVERY_MODE PRE_TEST
                     PROPERTIES ENVIRONMENT "QARM_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS usb_umockdev_tests TIMEOUT 600)
