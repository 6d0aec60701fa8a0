# Unit tests of services/process: the spawner's output files and the DDS domain locks.
add_executable(process_tests spawn_test.cpp)
target_link_libraries(process_tests PRIVATE isac_process GTest::gtest_main)
isac_project_target(process_tests)
gtest_discover_tests(process_tests DISCOVERY_TIMEOUT 60)
