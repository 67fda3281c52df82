add_library(qarm_config
  src/client_file.cpp
  src/collision_keys.cpp
  src/config_error.cpp
  src/config_schema.cpp
  src/daemon_config.cpp
  src/gains_loader.cpp
  src/hardware_rules.cpp
  src/robot_loader.cpp
  src/scenario.cpp
  src/trajectory_limits.cpp
  src/waypoints.cpp
  src/yaml_reader.cpp)
add_library(qarm::config ALIAS qarm_config)
target_include_directories(qarm_config PUBLIC include PRIVATE src)
target_link_libraries(qarm_config PUBLIC qarm::controller qarm::sim_backend PRIVATE yaml-cpp)
qarm_set_warnings(qarm_config)
