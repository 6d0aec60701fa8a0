# isac_twin_core: the lockstep twin on Fast DDS (uses sim, the DDS contract of idl/): the
# lockstep core without DDS (lockstep.*), the two transports (transport.*), the answer table, fixed-memory timing histograms, input checks, the host-wide domain lock;
# isac_twin_api: the live twin behind the HTTP API (services/api's TwinControl), its run
# history in the SQLite store (services/store) and the state's JSON text;
# isac-twin: its command line.
add_library(isac_twin_core STATIC
  twin.cpp twin_peers.cpp lockstep.cpp transport.cpp answers.cpp histogram.cpp validate.cpp policy_offer.cpp
  domain_lock.cpp)
target_link_libraries(isac_twin_core PUBLIC isac_sim isac_dds isac_wire)
isac_project_target(isac_twin_core)

add_library(isac_twin_api STATIC twin_api.cpp store_history.cpp twin_policy.cpp state_json.cpp run_budget.cpp)
target_link_libraries(isac_twin_api PUBLIC isac_twin_core isac_api isac_store PRIVATE isac_digest)
isac_project_target(isac_twin_api)

add_executable(isac-twin main.cpp)
target_link_libraries(isac-twin PRIVATE isac_twin_api isac_jobs isac_cli isac_scenario isac_dds_environment isac_process)
isac_project_target(isac-twin)
