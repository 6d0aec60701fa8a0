# isac_uav_core: UAVs served over DDS behind a policy-backend interface (scripted now, the
# learned policy when agents/policy lands); isac-agent: its command line.
if(NOT ISAC_WITH_DDS)
  return()
endif()

add_library(isac_uav_core STATIC policy_backend.cpp agent.cpp)
target_include_directories(isac_uav_core PUBLIC ${CMAKE_SOURCE_DIR}/agents)
target_link_libraries(isac_uav_core PUBLIC isac_sim isac_scripted isac_dds)
isac_project_target(isac_uav_core)
# The learned policy backend (--checkpoint), when the policy library is built.
if(TARGET isac_policy)
  target_sources(isac_uav_core PRIVATE checkpoint_backend.cpp)
  target_compile_definitions(isac_uav_core PUBLIC ISAC_AGENT_WITH_POLICY=1)
  target_link_libraries(isac_uav_core PUBLIC isac_policy)
endif()

add_executable(isac-agent main.cpp)
target_link_libraries(isac-agent PRIVATE isac_uav_core isac_args)
isac_project_target(isac-agent)
