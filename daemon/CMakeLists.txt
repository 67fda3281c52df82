add_library(qarm_daemon src/telemetry.cpp src/closed_loop_simulation.cpp src/sweep.cpp)
find_package(Threads REQUIRED)
add_library(qarm::daemon ALIAS qarm_daemon)
target_include_directories(qarm_daemon PUBLIC include PRIVATE src)
target_link_libraries(qarm_daemon PUBLIC qarm::config qarm::sim_backend nlohmann_json::nlohmann_json Threads::Threads)
qarm_set_warnings(qarm_daemon)

add_executable(qarm-sim src/qarm_sim_main.cpp)
target_link_libraries(qarm-sim PRIVATE qarm::daemon CLI11::CLI11)
qarm_set_warnings(qarm-sim)

add_executable(qarm-model src/qarm_model_main.cpp)
target_link_libraries(qarm-model PRIVATE qarm::config qarm::controller CLI11::CLI11 nlohmann_json::nlohmann_json)
qarm_set_warnings(qarm-model)

add_executable(qarm-sweep src/qarm_sweep_main.cpp)
target_link_libraries(qarm-sweep PRIVATE qarm::daemon CLI11::CLI11)
qarm_set_warnings(qarm-sweep)
