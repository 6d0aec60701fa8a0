# Google Benchmark programs (speed only; never part of the test suite).
add_executable(sim_bench sim_bench.cpp)
target_link_libraries(sim_bench PRIVATE isac_sim isac_cli isac_scenario benchmark::benchmark)
isac_project_target(sim_bench)

# twin_latency: lockstep step latency of the DDS twin with M agent processes (not a
# Google Benchmark: it orchestrates processes). Built with the twin and the agent.
if(TARGET isac_twin_core AND TARGET isac-agent)
  add_executable(twin_latency twin_latency.cpp)
  target_compile_definitions(twin_latency PRIVATE
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(twin_latency PRIVATE isac_twin_core isac_scripted isac_cli isac_scenario isac_dds_environment isac_process)
  add_dependencies(twin_latency isac-agent)
  isac_project_target(twin_latency)
endif()

# api_bench: the twin's HTTP API under wrk and 64 stream clients while the twin steps with M
# agent processes, and the twin's step latency in each phase (needs wrk at run time).
if(TARGET isac_twin_api AND TARGET isac-agent)
  add_executable(api_bench api_bench.cpp)
  target_compile_definitions(api_bench PRIVATE
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(api_bench PRIVATE isac_twin_api isac_scripted isac_cli isac_scenario isac_dds_environment isac_process)
  add_dependencies(api_bench isac-agent)
  isac_project_target(api_bench)
endif()

# sim_sweep: the world model's cost table over M x q with the time per part and the fitted
# exponents (docs/scale.md). Not a Google Benchmark: it caps the time per cell.
add_executable(sim_sweep sim_sweep.cpp)
target_link_libraries(sim_sweep PRIVATE isac_sim isac_cli isac_scenario)
isac_project_target(sim_sweep)

# uav_decision: an agent's decision time per UAV with the learned policy, per-UAV forwards
# against one forward over the agent's UAVs (docs/scale.md). Needs the policy library.
if(TARGET isac_policy)
  add_executable(uav_decision uav_decision.cpp)
  target_link_libraries(uav_decision PRIVATE isac_policy isac_cli isac_scenario)
  isac_project_target(uav_decision)
endif()

# coverage_bounds: the lawnmower with longer episodes (the sensable ceiling), a centralised
# sweep and a base-station hover on a scenario's episodes (docs/results.md). Not a benchmark.
add_executable(coverage_bounds coverage_bounds.cpp)
target_link_libraries(coverage_bounds PRIVATE isac_scripted isac_sim)
isac_project_target(coverage_bounds)
