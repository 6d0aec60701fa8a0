# isac_test_support: what the tests and benchmarks that run the programs share: a process
# spawner and the per-id lock that keeps two test runs off one DDS domain.
add_library(isac_test_support STATIC spawn.cpp)
target_link_libraries(isac_test_support PUBLIC isac_sim)
isac_project_target(isac_test_support)
