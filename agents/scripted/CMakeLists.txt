# isac_scripted: the scripted baseline swarms (random, greedy, lawnmower, lanes, cluster_hunter). No Torch, no DDS.
add_library(isac_scripted scripted.cpp structured.cpp swarm_runner.cpp)
target_link_libraries(isac_scripted PUBLIC isac_sim)
isac_project_target(isac_scripted)
