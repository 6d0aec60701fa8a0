# isac_scripted: the scripted baseline swarms (random, greedy, lawnmower). No Torch, no DDS.
add_library(isac_scripted scripted.cpp swarm_runner.cpp)
target_link_libraries(isac_scripted PUBLIC isac_sim)
isac_project_target(isac_scripted)
