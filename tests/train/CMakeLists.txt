# Tests of the trainer (isac_train): the train section's option table (against the docs), the
# epoch log formats, reward shaping and returns on hand-worked examples, determinism, resume,
# SIGKILL, a tiny run, isac figures at toy size, the training state of checkpoints, and
# data-parallel runs of 2 ranks (loopback and two network namespaces).
find_package(Torch REQUIRED)
add_executable(train_tests train_test.cpp mappo_test.cpp isac_train_process_test.cpp train_config_test.cpp epoch_stats_test.cpp reward_shaping_test.cpp
                           returns_test.cpp figures_test.cpp checkpoint_state_test.cpp distributed_test.cpp)
target_compile_definitions(train_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}" ISAC_DOCS_DIR="${CMAKE_SOURCE_DIR}/docs"
                                               ISAC_BINARY="$<TARGET_FILE:isac>")
target_link_libraries(train_tests PRIVATE isac_train torch GTest::gtest_main)
add_dependencies(train_tests isac)
isac_project_target(train_tests)
gtest_discover_tests(train_tests DISCOVERY_TIMEOUT 60)
