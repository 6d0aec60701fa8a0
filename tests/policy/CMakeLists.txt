# Tests of the learned policy (isac_policy): network gradients, shapes, actors, checkpoints.
find_package(Torch REQUIRED)
add_executable(policy_tests policy_test.cpp network_test.cpp gemm_test.cpp)
target_compile_definitions(policy_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(policy_tests PRIVATE isac_policy torch GTest::gtest_main)
isac_project_target(policy_tests)
gtest_discover_tests(policy_tests DISCOVERY_TIMEOUT 60)
