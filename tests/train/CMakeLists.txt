# Tests of the trainer (isac_train): config, determinism, resume, SIGKILL, a tiny run.
add_executable(train_tests train_test.cpp figures_test.cpp)
target_compile_definitions(train_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}" ISAC_BINARY="$<TARGET_FILE:isac>")
target_link_libraries(train_tests PRIVATE isac_train GTest::gtest_main)
add_dependencies(train_tests isac)
isac_project_target(train_tests)
gtest_discover_tests(train_tests DISCOVERY_TIMEOUT 60)
