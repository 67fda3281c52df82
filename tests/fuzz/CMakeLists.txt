# libFuzzer targets; configure with clang and -DQARM_FUZZ=ON (scripts/test/fuzz.sh does).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "QARM_FUZZ needs clang (libFuzzer): CXX=clang++")
endif()
add_executable(qarm_frame_decoder_fuzz frame_decoder_fuzz.cpp ${PROJECT_SOURCE_DIR}/hal/src/qflex_protocol.cpp)
target_include_directories(qarm_frame_decoder_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(qarm_frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -gline-tables-only -O1)
target_link_options(qarm_frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The command socket's request parser (daemon/protocol/src/command_protocol.cpp, nlohmann-json only).
find_package(nlohmann_json REQUIRED)
add_executable(qarm_command_request_fuzz command_request_fuzz.cpp ${PROJECT_SOURCE_DIR}/daemon/protocol/src/command_protocol.cpp)
target_include_directories(qarm_command_request_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/daemon/protocol/include)
target_link_libraries(qarm_command_request_fuzz PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(qarm_command_request_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -gline-tables-only -O1)
target_link_options(qarm_command_request_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The YAML loaders, on the config library as it is built for the fuzz tree (scripts/test/fuzz.sh
# builds it with -fsanitize=fuzzer-no-link,address,undefined so its code is covered too).
add_executable(qarm_config_loader_fuzz config_loader_fuzz.cpp)
target_link_libraries(qarm_config_loader_fuzz PRIVATE qarm::config)
target_compile_definitions(qarm_config_loader_fuzz PRIVATE QARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(qarm_config_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -gline-tables-only -O1)
target_link_options(qarm_config_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
