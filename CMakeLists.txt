# isac-twin: UAV-swarm bistatic ISAC digital twin. See README.md and docs/.
cmake_minimum_required(VERSION 3.25)
project(isac_twin VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
if(NOT DEFINED CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 20)
endif()
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ISAC_WITH_TORCH "Build the learning modules (LibTorch)" ON)
option(ISAC_WITH_DDS "Build the DDS twin and agents (Fast DDS)" ON)
option(ISAC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ISAC_BUILD_BENCH "Build the Google Benchmark programs" ON)

find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)

# Warnings are errors on project code (never on generated or third-party code).
function(isac_project_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
endfunction()

# Absolute path of the shipped config folder, the default for every executable.
set(ISAC_CONFIG_DIR "${CMAKE_SOURCE_DIR}/config")
set(ISAC_SOURCE_DIR "${CMAKE_SOURCE_DIR}")

if(ISAC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(ISAC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(services/sim)
add_subdirectory(agents/scripted)
foreach(dir agents/policy services/train idl services/twin agents/uav)
  if(EXISTS "${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(tools/isac)
if(ISAC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(ISAC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
