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

# The shipped config folder, for the tests only: executables find config/ at run time
# (services/cli/config_path.hpp), never through a path compiled into them.
set(ISAC_CONFIG_DIR "${CMAKE_SOURCE_DIR}/config")

# Include paths equal repository paths: #include "services/sim/world.hpp".
include_directories(${CMAKE_SOURCE_DIR})

if(ISAC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(ISAC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(services/sim)
# policy/ and train/ build their Torch-free config libraries always, the rest with LibTorch.
add_subdirectory(agents/policy)
add_subdirectory(services/train)
add_subdirectory(services/cli)
add_subdirectory(services/scenario)
add_subdirectory(services/api)
add_subdirectory(agents/scripted)
add_subdirectory(services/report)
add_subdirectory(services/store)
add_subdirectory(services/digest)
add_subdirectory(services/jobs)
add_subdirectory(services/process)
if(ISAC_WITH_DDS)
  add_subdirectory(idl)
  add_subdirectory(services/dds)
  add_subdirectory(services/twin)
  add_subdirectory(agents/uav)
endif()
add_subdirectory(tools/isac)
# The web dashboard (web/, docs/dashboard.md): bundled into web/dist by npm when node and npm
# are there (tests/web runs it in Chromium); isac-twin --http serves that folder at / by default.
set(ISAC_WEB_DIST_DIR "${CMAKE_SOURCE_DIR}/web/dist")
add_subdirectory(web)
if(TARGET isac-twin)
  target_compile_definitions(isac-twin PRIVATE ISAC_WEB_DIST_DIR="${ISAC_WEB_DIST_DIR}")
endif()
if(ISAC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The Python package (python/, docs/python.md), when Debian's python3-dev, python3-numpy and
# pybind11-dev are there; always the Debian interpreter, never another python3 on PATH.
option(ISAC_WITH_PYTHON "Build the isac_twin Python package (pybind11)" ON)
if(ISAC_WITH_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  if(Python3_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 2.10 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "isac_twin Python package NOT built: needs python3-dev, python3-numpy and pybind11-dev "
                   "(scripts/setup) for ${Python3_EXECUTABLE}")
  endif()
endif()
if(ISAC_BUILD_TESTS)
  add_subdirectory(tests)
endif()

