# Unit tests of services/process: the spawner's output files, the DDS domain locks and the CPU sets.
add_executable(process_tests spawn_test.cpp cpu_set_test.cpp)
target_link_libraries(process_tests PRIVATE isac_process GTest::gtest_main)
isac_project_target(process_tests)
gtest_discover_tests(process_tests DISCOVERY_TIMEOUT 60)
