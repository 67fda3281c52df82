# libqarm_fake_hil.so: a fake of Quanser's HIL SDK (a stock QArm behind a qarm_usb board on the
# simulated plant) for the tests and for a qarmd run by them. Processes that dlopen it link the
# same qarm static libraries, so everything but the C functions is hidden: compiled hidden, and
# the version script exports only hil_*, msg_* and fake_hil_*.
add_library(qarm_fake_hil SHARED
  fake_hil_api.cpp fake_board.cpp servo_arm.cpp fault_schedule.cpp fake_settings.cpp card_options.cpp
  error_messages.cpp)
target_include_directories(qarm_fake_hil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qarm_fake_hil PRIVATE qarm::sim_backend qarm::config qarm::controller)
set_target_properties(qarm_fake_hil PROPERTIES
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fake_hil.map)
target_link_options(qarm_fake_hil PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/fake_hil.map")
qarm_set_warnings(qarm_fake_hil)
