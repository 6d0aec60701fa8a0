# End-to-end tests of the isac command line: exit codes, JSON keys, error messages.
add_executable(isac_cli_tests isac_cli_test.cpp)
target_compile_definitions(isac_cli_tests PRIVATE
  ISAC_BIN="$<TARGET_FILE:isac>" ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(isac_cli_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(isac_cli_tests isac)
isac_project_target(isac_cli_tests)
gtest_discover_tests(isac_cli_tests DISCOVERY_TIMEOUT 60)
