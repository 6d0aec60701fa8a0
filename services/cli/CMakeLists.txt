# isac_cli: what every executable's command line shares: the strict option parser, the
# exit-code mapping, where the default config is found, and the one config load that validates
# the whole scenario (sim, policy and train sections, memory). Below every executable.
add_library(isac_cli STATIC args.cpp config_path.cpp validated_config.cpp)
target_link_libraries(isac_cli PUBLIC isac_sim isac_policy_config isac_train_config)
isac_project_target(isac_cli)
