# Unit tests of services/scenario: the whole-config load every program does.
add_executable(scenario_tests validated_config_test.cpp)
target_compile_definitions(scenario_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(scenario_tests PRIVATE isac_scenario GTest::gtest_main)
isac_project_target(scenario_tests)
gtest_discover_tests(scenario_tests DISCOVERY_TIMEOUT 60)
