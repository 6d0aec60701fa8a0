# Tests of the DDS twin: input checks, the answer table's claims, flat memory over a long run,
# and the twin and agents as real processes on loopback (equivalence with the in-process
# runner, faults, bad input, domain isolation), two twins on one domain and the answer
# counters. Each test picks random domain ids. (services/dds's tests are in tests/dds, the
# agent's in tests/uav.)
add_executable(twin_tests validate_test.cpp twin_process_test.cpp two_twins_test.cpp answer_claim_test.cpp)
isac_program_test(twin_tests)
target_link_libraries(twin_tests PRIVATE isac_twin_core isac_scripted isac_test_support GTest::gtest_main)
if(TARGET isac_policy)
  # The learned-policy agent is built: test it over DDS too.
  target_compile_definitions(twin_tests PRIVATE ISAC_TEST_WITH_POLICY=1)
endif()
isac_project_target(twin_tests)
gtest_discover_tests(twin_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)

# The twin's memory over 100,000 lockstep steps over DDS: about 2-3 minutes alone, more on a
# loaded 2-core machine, so it has a longer limit of its own.
add_executable(twin_memory_tests twin_memory_test.cpp)
isac_program_test(twin_memory_tests)
target_link_libraries(twin_memory_tests PRIVATE isac_twin_core isac_scripted isac_test_support GTest::gtest_main)
isac_project_target(twin_memory_tests)
gtest_discover_tests(twin_memory_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

# The lockstep's rules, the host-wide domain lock and the timing histogram of the twin, without
# DDS or processes.
add_executable(lockstep_tests lockstep_test.cpp domain_lock_test.cpp histogram_test.cpp)
target_compile_definitions(lockstep_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(lockstep_tests PRIVATE isac_twin_core GTest::gtest_main)
isac_project_target(lockstep_tests)
gtest_discover_tests(lockstep_tests DISCOVERY_TIMEOUT 60)

# The twin behind the API without processes (services/twin's isac_twin_api): the state's JSON
# text against dds::to_json, the metrics text made once per state, the checkpoint listing
# against links out of its folders.
add_executable(twin_api_tests state_json_test.cpp twin_metrics_test.cpp checkpoint_listing_test.cpp)
target_compile_definitions(twin_api_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(twin_api_tests PRIVATE isac_twin_api isac_wire GTest::gtest_main)
isac_project_target(twin_api_tests)
gtest_discover_tests(twin_api_tests DISCOVERY_TIMEOUT 60)

# The lifecycle soak's short version (bench/lifecycle_soak.py, docs/twin.md "Lifecycle soak"):
# two cycles of twin SIGKILL and stop with restarts, a scenario PUT, a 2-3 s pause with a step,
# an agent SIGKILL and an agent SIGSTOP, on a reserved DDS domain, with the build's programs.
if(TARGET isac-twin AND TARGET isac-agent AND TARGET isac)
  add_test(NAME LifecycleSoak.TwoShortCycles
           COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/bench/lifecycle_soak.py --cycles 2 --pause-s 2,3
                   --twin $<TARGET_FILE:isac-twin> --agent $<TARGET_FILE:isac-agent> --isac $<TARGET_FILE:isac>
                   --config ${CMAKE_SOURCE_DIR}/config/paper.json)
  set_tests_properties(LifecycleSoak.TwoShortCycles PROPERTIES TIMEOUT 600)
endif()
