add_library(qarm_controller
  src/baseline_controllers.cpp
  src/dynamics.cpp
  src/joint_controller.cpp
  src/performance_envelope.cpp
  src/ppc_controller.cpp
  src/trajectory.cpp
  src/velocity_estimator.cpp)
add_library(qarm::controller ALIAS qarm_controller)
target_include_directories(qarm_controller PUBLIC include PRIVATE src)
target_link_libraries(qarm_controller PUBLIC Eigen3::Eigen PRIVATE qarm_kdl)
qarm_set_warnings(qarm_controller)
