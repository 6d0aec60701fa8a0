# isac_twin_core: the lockstep twin on Fast DDS (uses sim, the DDS contract of idl/);
# isac-twin: its command line.
if(NOT ISAC_WITH_DDS)
  return()
endif()

add_library(isac_twin_core STATIC twin.cpp validate.cpp)
target_include_directories(isac_twin_core PUBLIC ${CMAKE_SOURCE_DIR}/services)
target_link_libraries(isac_twin_core PUBLIC isac_sim isac_dds)
isac_project_target(isac_twin_core)

add_executable(isac-twin main.cpp)
target_compile_definitions(isac-twin PRIVATE ISAC_DEFAULT_CONFIG="${ISAC_CONFIG_DIR}/paper.json")
target_link_libraries(isac-twin PRIVATE isac_twin_core isac_args)
isac_project_target(isac-twin)
