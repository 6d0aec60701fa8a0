# Unit tests of services/digest.
add_executable(digest_tests sha256_test.cpp)
target_link_libraries(digest_tests PRIVATE isac_digest GTest::gtest_main)
isac_project_target(digest_tests)
gtest_discover_tests(digest_tests DISCOVERY_TIMEOUT 60)
