# Deployment tests: several hosts as network namespaces the test makes (root only; skipped
# otherwise), with the UDP transport and packet loss.
add_executable(deploy_tests multi_host_test.cpp)
target_compile_definitions(deploy_tests PRIVATE
  ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
  ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
  ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>"
  ISAC_CLI_EXE="$<TARGET_FILE:isac>")
target_link_libraries(deploy_tests PRIVATE isac_twin_core isac_scripted isac_test_support GTest::gtest_main)
add_dependencies(deploy_tests isac-twin isac-agent isac)
isac_project_target(deploy_tests)
gtest_discover_tests(deploy_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
