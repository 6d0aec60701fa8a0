# Tests of agents/uav: without DDS, the run tracker (which run an agent serves, clock driven by
# the test), the decision batch, the --uav ranges and the backends' batch call; and the agent as
# a real process.
add_executable(uav_tests run_tracker_test.cpp decision_batch_test.cpp)
target_link_libraries(uav_tests PRIVATE isac_uav_core GTest::gtest_main)
isac_project_target(uav_tests)
gtest_discover_tests(uav_tests DISCOVERY_TIMEOUT 60)

# The agent's batch without DDS: --uav ranges and the backends' act_batch against per-UAV calls.
add_executable(agent_batch_tests agent_batch_test.cpp)
target_compile_definitions(agent_batch_tests PRIVATE
  ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
  ISAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(agent_batch_tests PRIVATE isac_uav_core GTest::gtest_main)
if(TARGET isac_policy)
  target_compile_definitions(agent_batch_tests PRIVATE ISAC_TEST_WITH_POLICY=1)
endif()
isac_project_target(agent_batch_tests)
gtest_discover_tests(agent_batch_tests DISCOVERY_TIMEOUT 60)

# Agents that cannot serve say so, as real isac-agent processes beside an isac-twin on loopback
# (an id the scenario lacks, one above the maximum, a checkpoint that does not fit).
add_executable(uav_process_tests agent_faults_test.cpp)
isac_program_test(uav_process_tests)
target_link_libraries(uav_process_tests PRIVATE isac_twin_core isac_scripted isac_test_support GTest::gtest_main)
if(TARGET isac_policy)
  target_compile_definitions(uav_process_tests PRIVATE ISAC_TEST_WITH_POLICY=1)
endif()
isac_project_target(uav_process_tests)
gtest_discover_tests(uav_process_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
