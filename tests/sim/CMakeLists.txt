add_executable(sim_tests
  json_reader_test.cpp config_test.cpp rng_test.cpp fast_math_test.cpp sensing_test.cpp radio_test.cpp
  world_test.cpp target_motion_test.cpp target_structure_test.cpp snapshot_test.cpp episode_stats_test.cpp
  memory_budget_test.cpp runner_test.cpp)
target_compile_definitions(sim_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(sim_tests PRIVATE isac_sim GTest::gtest_main)
isac_project_target(sim_tests)
gtest_discover_tests(sim_tests DISCOVERY_TIMEOUT 60)
