# libFuzzer targets; configure with clang and -DQARM_FUZZ=ON (scripts/fuzz.sh does).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "QARM_FUZZ needs clang (libFuzzer): CXX=clang++")
endif()
add_executable(qarm_frame_decoder_fuzz frame_decoder_fuzz.cpp ${PROJECT_SOURCE_DIR}/hal/src/qflex_protocol.cpp)
target_include_directories(qarm_frame_decoder_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/hal/include)
target_compile_options(qarm_frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(qarm_frame_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
