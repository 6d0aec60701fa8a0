# isac_twin_core: the lockstep twin on Fast DDS (uses sim, the DDS contract of idl/);
# isac-twin: its command line.
add_library(isac_twin_core STATIC twin.cpp validate.cpp)
target_link_libraries(isac_twin_core PUBLIC isac_sim isac_dds)
isac_project_target(isac_twin_core)

add_executable(isac-twin main.cpp)
target_link_libraries(isac-twin PRIVATE isac_twin_core isac_cli)
isac_project_target(isac-twin)
