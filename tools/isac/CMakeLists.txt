# isac: the command line (snapshot, eval, bench; train and figures with LibTorch; monitor
# with Fast DDS).
add_executable(isac main.cpp cmd_snapshot.cpp cmd_eval.cpp cmd_bench.cpp)
target_link_libraries(isac PRIVATE isac_sim isac_scripted isac_cli isac_scenario)
isac_project_target(isac)
# The learning subcommands (train, bench train, eval --policy CHECKPOINT) when LibTorch is built.
if(TARGET isac_train)
  target_sources(isac PRIVATE cmd_train.cpp cmd_figures.cpp cmd_checkpoint.cpp)
  target_compile_definitions(isac PRIVATE ISAC_HAVE_TORCH=1)
  target_link_libraries(isac PRIVATE isac_train isac_policy isac_digest)
endif()
# isac monitor, when the DDS twin is built.
if(TARGET isac_dds)
  target_sources(isac PRIVATE cmd_monitor.cpp)
  target_compile_definitions(isac PRIVATE ISAC_WITH_DDS=1)
  target_link_libraries(isac PRIVATE isac_dds isac_dds_environment)
endif()
