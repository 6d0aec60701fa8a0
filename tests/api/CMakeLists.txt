# Tests of the HTTP/JSON API: every route with good and bad input against a server on
# 127.0.0.1:0 with a fake TwinControl, and the OpenAPI document walked against the server.
add_executable(api_tests api_server_test.cpp)
target_compile_definitions(api_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(api_tests PRIVATE isac_api GTest::gtest_main)
isac_project_target(api_tests)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
