# isac_sim: the world model. No Torch, no DDS, no HTTP.
add_library(isac_sim
  json_reader.cpp config.cpp config_params.cpp rng.cpp sensing.cpp radio.cpp world.cpp snapshot.cpp episode_stats.cpp
  throughput.cpp memory_budget.cpp)
target_link_libraries(isac_sim PUBLIC nlohmann_json::nlohmann_json)
isac_project_target(isac_sim)
