# Tests of the HTTP/JSON API: every route with good and bad input against a server on
# 127.0.0.1:0 with a fake TwinControl, and the OpenAPI document walked against the server; and
# isac-twin --http end to end with a scripted agent, also under 64 stream clients and readers.
add_executable(api_tests api_server_test.cpp event_hub_test.cpp stream_test.cpp)
target_compile_definitions(api_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(api_tests PRIVATE isac_api GTest::gtest_main)
isac_project_target(api_tests)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

if(ISAC_WITH_DDS)
  # End to end: a real isac-twin --http with a scripted isac-agent on a reserved DDS domain.
  add_executable(api_twin_tests twin_http_test.cpp)
  target_compile_definitions(api_twin_tests PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(api_twin_tests PRIVATE isac_api isac_store isac_dds isac_scripted isac_test_support GTest::gtest_main)
  add_dependencies(api_twin_tests isac-twin isac-agent)
  isac_project_target(api_twin_tests)
  gtest_discover_tests(api_twin_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240)

  # A real isac-twin --http under 64 stream clients, readers and control commands; the state's
  # JSON text against dds::to_json.
  add_executable(api_twin_stream_tests twin_stream_test.cpp state_json_test.cpp)
  target_compile_definitions(api_twin_stream_tests PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(api_twin_stream_tests PRIVATE isac_twin_api isac_wire isac_scripted isac_test_support GTest::gtest_main)
  add_dependencies(api_twin_stream_tests isac-twin isac-agent)
  isac_project_target(api_twin_stream_tests)
  gtest_discover_tests(api_twin_stream_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 400)
endif()
