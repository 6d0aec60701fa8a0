# isac_cli: what every executable's command line shares: the strict option parser, the
# exit-code mapping, where the default config is found, and the one config load that validates
# the whole scenario (sim, policy and train sections, memory). Below every executable.
add_library(isac_cli STATIC args.cpp config_path.cpp validated_config.cpp)
target_link_libraries(isac_cli PUBLIC isac_sim isac_policy_config isac_train_config)
isac_project_target(isac_cli)

# isac_dds_environment: the DDS settings of a deployment read from the environment
# (ISAC_DDS_*, ROS_DISCOVERY_SERVER), for the mains of the DDS programs only.
if(ISAC_WITH_DDS)
  add_library(isac_dds_environment STATIC dds_environment.cpp)
  target_link_libraries(isac_dds_environment PUBLIC isac_dds)
  isac_project_target(isac_dds_environment)
endif()
