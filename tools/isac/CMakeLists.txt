# isac: the command line (snapshot, eval, bench, and the learning/twin subcommands as they land).
# isac_args: its strict flag parser, shared with isac-twin and isac-agent, and the process
# spawner of the benchmarks and tests that run those programs.
add_library(isac_args STATIC args.cpp spawn.cpp)
target_include_directories(isac_args PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(isac_args PUBLIC isac_sim)
isac_project_target(isac_args)

add_executable(isac main.cpp cmd_snapshot.cpp cmd_eval.cpp cmd_bench.cpp)
target_include_directories(isac PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(isac PRIVATE ISAC_DEFAULT_CONFIG="${ISAC_CONFIG_DIR}/paper.json")
target_link_libraries(isac PRIVATE isac_sim isac_scripted isac_args)
isac_project_target(isac)
# The learning subcommands (train, bench train, eval --policy CHECKPOINT) when LibTorch is built.
if(TARGET isac_train)
  target_sources(isac PRIVATE cmd_train.cpp cmd_figures.cpp)
  target_compile_definitions(isac PRIVATE ISAC_HAVE_TORCH=1)
  target_link_libraries(isac PRIVATE isac_train isac_policy)
endif()
# isac monitor, when the DDS twin is built.
if(TARGET isac_dds)
  target_sources(isac PRIVATE cmd_monitor.cpp)
  target_compile_definitions(isac PRIVATE ISAC_WITH_DDS=1)
  target_link_libraries(isac PRIVATE isac_dds)
endif()
