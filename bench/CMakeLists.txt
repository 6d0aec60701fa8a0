# Google Benchmark programs (speed only; never part of the test suite).
add_executable(sim_bench sim_bench.cpp)
target_compile_definitions(sim_bench PRIVATE ISAC_DEFAULT_CONFIG="${ISAC_CONFIG_DIR}/paper.json")
target_link_libraries(sim_bench PRIVATE isac_sim benchmark::benchmark)
isac_project_target(sim_bench)
