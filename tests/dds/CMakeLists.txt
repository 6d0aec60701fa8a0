# Tests of services/dds: the QoS contract (XML = code, loopback only), the wire conversions
# (round trips, also through the twin's answer table) and the counters table, the XML profile
# as the programs apply it, and DDS Security end to end with a twin and an agent on loopback.
# Each test picks random domain ids.
add_executable(dds_tests qos_test.cpp wire_test.cpp profile_test.cpp security_test.cpp)
isac_program_test(dds_tests)
target_link_libraries(dds_tests PRIVATE isac_dds isac_wire isac_twin_core isac_scripted isac_test_support GTest::gtest_main)
isac_project_target(dds_tests)
gtest_discover_tests(dds_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
