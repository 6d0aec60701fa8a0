# Unit tests of services/cli: the strict option parser, the exit-code mapping and where the
# default config is found.
add_executable(cli_tests args_test.cpp config_path_test.cpp)
target_compile_definitions(cli_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(cli_tests PRIVATE isac_cli GTest::gtest_main)
isac_project_target(cli_tests)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60)
