# Unit tests of services/store: the episode field table, round trips of every record, uint64 run ids, pagination, CSV,
# job and evaluation state changes, schema migration and refusals, concurrency, and durability across a
# SIGKILLed writer process.
find_package(SQLite3 REQUIRED)
add_executable(store_tests episode_fields_test.cpp records_test.cpp store_test.cpp schema_test.cpp durability_test.cpp evaluations_test.cpp)
target_link_libraries(store_tests PRIVATE isac_store SQLite::SQLite3 Threads::Threads GTest::gtest_main)
isac_project_target(store_tests)
gtest_discover_tests(store_tests DISCOVERY_TIMEOUT 60)
