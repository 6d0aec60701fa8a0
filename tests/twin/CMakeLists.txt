# Tests of the DDS twin: input checks, the QoS contract (XML = code, loopback only), the wire
# conversions and answer table (round trips), flat memory over a long run, and the
# twin and agents as real processes on loopback (equivalence with the in-process runner,
# faults, bad input, domain isolation), the XML profile as the programs apply it, two twins
# on one domain, the answer counters, agents that cannot serve, and the DDS settings that
# the programs' mains read from the environment. Each test picks random domain ids.
add_executable(twin_tests
  validate_test.cpp qos_test.cpp wire_test.cpp twin_process_test.cpp twin_memory_test.cpp profile_test.cpp
  two_twins_test.cpp agent_faults_test.cpp answer_claim_test.cpp security_test.cpp dds_environment_test.cpp)
target_compile_definitions(twin_tests PRIVATE
  ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
  ISAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
  ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>"
  ISAC_CLI_EXE="$<TARGET_FILE:isac>")
target_link_libraries(twin_tests PRIVATE isac_twin_core isac_scripted isac_dds_environment isac_test_support
  GTest::gtest_main)
add_dependencies(twin_tests isac-twin isac-agent isac)
if(TARGET isac_policy)
  # The learned-policy agent is built: test it over DDS too.
  target_compile_definitions(twin_tests PRIVATE ISAC_TEST_WITH_POLICY=1)
endif()
isac_project_target(twin_tests)
gtest_discover_tests(twin_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)

# The lockstep's rules and the host-wide domain lock of the twin, without DDS or processes.
add_executable(lockstep_tests lockstep_test.cpp domain_lock_test.cpp)
target_compile_definitions(lockstep_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(lockstep_tests PRIVATE isac_twin_core GTest::gtest_main)
isac_project_target(lockstep_tests)
gtest_discover_tests(lockstep_tests DISCOVERY_TIMEOUT 60)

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
