# isac_cli: what every executable's command line shares: the strict option parser, the
# exit-code mapping, and where the default config is found. Below every executable.
add_library(isac_cli STATIC args.cpp config_path.cpp)
target_link_libraries(isac_cli PUBLIC isac_sim)
isac_project_target(isac_cli)
