# isac_cli: what every executable's command line shares: the strict option parser, the
# exit-code mapping, where the default config is found. Below every executable: it knows no
# section of the scenario but sim's errors (whole-config validation is services/scenario's).
add_library(isac_cli STATIC args.cpp config_path.cpp)
target_link_libraries(isac_cli PUBLIC isac_sim)
isac_project_target(isac_cli)

# isac_dds_environment: the DDS settings of a deployment read from the environment
# (ISAC_DDS_*, ROS_DISCOVERY_SERVER), for the mains of the DDS programs only.
if(ISAC_WITH_DDS)
  add_library(isac_dds_environment STATIC dds_environment.cpp)
  target_link_libraries(isac_dds_environment PUBLIC isac_dds)
  isac_project_target(isac_dds_environment)
endif()
