# Tests of agents/uav without DDS: the run tracker (which run an agent serves, clock driven by
# the test) and the decision batch.
add_executable(uav_tests run_tracker_test.cpp decision_batch_test.cpp)
target_link_libraries(uav_tests PRIVATE isac_uav_core GTest::gtest_main)
isac_project_target(uav_tests)
gtest_discover_tests(uav_tests DISCOVERY_TIMEOUT 60)
