# isac_scenario: the one config load that validates the whole scenario (sim, policy and train
# sections, memory), for every program's main. It may know every section; services/cli may not.
add_library(isac_scenario STATIC validated_config.cpp)
target_link_libraries(isac_scenario PUBLIC isac_sim isac_policy_config isac_train_config)
isac_project_target(isac_scenario)
