# End-to-end tests of the command lines: exit codes, JSON keys, error messages, --help and the
# shared option rules of every executable (isac, isac-twin, isac-agent), and that every one
# validates the whole config on load.
add_executable(isac_cli_tests isac_cli_test.cpp command_line_test.cpp config_validation_test.cpp)
target_compile_definitions(isac_cli_tests PRIVATE
  ISAC_BIN="$<TARGET_FILE:isac>" ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(isac_cli_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(isac_cli_tests isac)
if(TARGET isac_train)
  target_compile_definitions(isac_cli_tests PRIVATE ISAC_TEST_WITH_TORCH=1)
endif()
if(TARGET isac-twin AND TARGET isac-agent)
  target_compile_definitions(isac_cli_tests PRIVATE ISAC_TEST_WITH_DDS=1
    ISAC_TWIN_BIN="$<TARGET_FILE:isac-twin>" ISAC_AGENT_BIN="$<TARGET_FILE:isac-agent>")
  add_dependencies(isac_cli_tests isac-twin isac-agent)
endif()
isac_project_target(isac_cli_tests)
gtest_discover_tests(isac_cli_tests DISCOVERY_TIMEOUT 60)

# scripts/compare-policies (Python 3 of Debian) against isac eval's per-episode results.
add_executable(compare_policies_tests compare_policies_test.cpp)
target_compile_definitions(compare_policies_tests PRIVATE
  ISAC_BIN="$<TARGET_FILE:isac>" ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}" ISAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(compare_policies_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(compare_policies_tests isac)
isac_project_target(compare_policies_tests)
gtest_discover_tests(compare_policies_tests DISCOVERY_TIMEOUT 60)
