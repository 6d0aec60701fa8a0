# isac_uav_core: UAVs served over DDS behind a policy-backend interface (scripted, or the
# learned policy of a checkpoint when LibTorch is built); isac-agent: its command line.
add_library(isac_uav_core STATIC policy_backend.cpp agent.cpp policy_offer_loader.cpp uav_ids.cpp run_tracker.cpp
  decision_batch.cpp agent_status.cpp)
target_link_libraries(isac_uav_core PUBLIC isac_sim isac_scripted isac_dds isac_wire PRIVATE isac_digest)
isac_project_target(isac_uav_core)
# The learned policy backend (--checkpoint), when the policy library is built.
if(TARGET isac_policy)
  target_sources(isac_uav_core PRIVATE checkpoint_backend.cpp)
  target_compile_definitions(isac_uav_core PUBLIC ISAC_AGENT_WITH_POLICY=1)
  target_link_libraries(isac_uav_core PUBLIC isac_policy)
endif()

add_executable(isac-agent main.cpp)
target_link_libraries(isac-agent PRIVATE isac_uav_core isac_cli isac_scenario isac_dds_environment)
isac_project_target(isac-agent)
