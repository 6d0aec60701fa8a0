# Unit tests of services/jobs with a fake `isac` shell script (fake_isac.hpp): queueing,
# progress, ETA, cancel, failure, restart and resume, validation, evaluations.
add_executable(jobs_tests job_runner_test.cpp)
target_compile_definitions(jobs_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(jobs_tests PRIVATE isac_jobs isac_api GTest::gtest_main)
isac_project_target(jobs_tests)
gtest_discover_tests(jobs_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
