# The five executables: thin mains over the libraries they run.
add_library(qarm_apps INTERFACE)  # guarded_main.hpp
add_library(qarm::apps ALIAS qarm_apps)
target_include_directories(qarm_apps INTERFACE include)

# Built into build/.../daemon/, where the README, the scripts and the tests look for them.
function(qarm_app name source)
  add_executable(${name} ${source})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/daemon)
  target_link_libraries(${name} PRIVATE qarm::apps CLI11::CLI11 ${ARGN})
  target_compile_definitions(${name} PRIVATE QARM_VERSION="${PROJECT_VERSION}")
  target_compile_options(${name} PRIVATE ${QARM_FRONT_END_OPTIMIZATION})  # CMakeLists.txt says why
  qarm_set_warnings(${name})
endfunction()

qarm_app(qarmd qarmd_main.cpp qarm::service qarm::backends)
qarm_app(qarmctl qarmctl_main.cpp qarm::protocol)
qarm_app(qarm-sim qarm_sim_main.cpp qarm::offline)
qarm_app(qarm-sweep qarm_sweep_main.cpp qarm::offline)
qarm_app(qarm-model qarm_model_main.cpp qarm::config qarm::controller nlohmann_json::nlohmann_json)
