# isac: the command line (snapshot, eval, bench, and the learning/twin subcommands as they land).
add_executable(isac main.cpp args.cpp cmd_snapshot.cpp cmd_eval.cpp cmd_bench.cpp)
target_include_directories(isac PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(isac PRIVATE ISAC_DEFAULT_CONFIG="${ISAC_CONFIG_DIR}/paper.json")
target_link_libraries(isac PRIVATE isac_sim isac_scripted)
isac_project_target(isac)
