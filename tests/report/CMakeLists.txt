# Tests of the report module (isac_report, no Torch): bands, figure files, the comparison table.
add_executable(report_tests report_test.cpp)
target_compile_definitions(report_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(report_tests PRIVATE isac_report GTest::gtest_main)
isac_project_target(report_tests)
gtest_discover_tests(report_tests DISCOVERY_TIMEOUT 60)
