# Unit tests of services/cli: the strict option parser, the exit-code mapping and where the
# default config is found.
add_executable(cli_tests args_test.cpp config_path_test.cpp)
target_compile_definitions(cli_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(cli_tests PRIVATE isac_cli GTest::gtest_main)
isac_project_target(cli_tests)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60)

# The DDS settings the programs' mains read from the environment (dds_environment.*), when the
# DDS programs are built.
if(TARGET isac_dds_environment)
  add_executable(cli_dds_tests dds_environment_test.cpp)
  target_compile_definitions(cli_dds_tests PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(cli_dds_tests PRIVATE isac_dds_environment isac_scripted isac_test_support GTest::gtest_main)
  isac_project_target(cli_dds_tests)
  gtest_discover_tests(cli_dds_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
endif()
