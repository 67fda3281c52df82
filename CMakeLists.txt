cmake_minimum_required(VERSION 3.25)
project(qarmd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(QARM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(QARM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(QARM_WERROR "Treat compiler warnings as errors" OFF)
option(QARM_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(QarmWarnings)

if(QARM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(orocos_kdl 1.5 REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Debian's orocos_kdl config exports include dirs and a library name, not an imported target.
add_library(qarm_kdl INTERFACE)
target_include_directories(qarm_kdl SYSTEM INTERFACE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(qarm_kdl INTERFACE ${orocos_kdl_LIBRARIES})

add_subdirectory(controller)
add_subdirectory(hal)
add_subdirectory(sim_backend)
add_subdirectory(config)
add_subdirectory(daemon)

if(QARM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(QARM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
