# Tests of the HTTP/JSON API: every route with good and bad input against a server on
# 127.0.0.1:0 with a fake TwinControl, and the OpenAPI document walked against the server; and
# isac-twin --http end to end with a scripted agent, also under 64 stream clients and readers.
add_executable(api_tests api_server_test.cpp request_checks_test.cpp slow_connections_test.cpp event_hub_test.cpp
                         stream_test.cpp worker_pool_test.cpp)
target_compile_definitions(api_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(api_tests PRIVATE isac_api GTest::gtest_main)
isac_project_target(api_tests)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

# The job routes with a real JobRunner and a fake `isac` script (tests/jobs/fake_isac.hpp).
add_executable(api_job_tests job_routes_test.cpp)
target_compile_definitions(api_job_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(api_job_tests PRIVATE isac_api isac_jobs GTest::gtest_main)
isac_project_target(api_job_tests)
gtest_discover_tests(api_job_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

if(ISAC_WITH_DDS)
  # End to end: a real isac-twin --http with a scripted isac-agent on a reserved DDS domain.
  add_executable(api_twin_tests twin_http_test.cpp twin_probe_test.cpp twin_disk_full_test.cpp
                                twin_memory_refusal_test.cpp twin_cpus_test.cpp)
  target_compile_definitions(api_twin_tests PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(api_twin_tests PRIVATE isac_api isac_store isac_dds isac_scripted isac_test_support isac_process
                                       GTest::gtest_main)
  add_dependencies(api_twin_tests isac-twin isac-agent)
  isac_project_target(api_twin_tests)
  gtest_discover_tests(api_twin_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240)

  # Policy activation end to end (the learned policy: LibTorch builds only).
  if(TARGET isac_policy)
    add_executable(api_policy_tests twin_policy_test.cpp)
    target_compile_definitions(api_policy_tests PRIVATE
      ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
      ISAC_MODELS_DIR="${CMAKE_SOURCE_DIR}/models"
      ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
      ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>"
      ISAC_CLI_EXE="$<TARGET_FILE:isac>")
    target_link_libraries(api_policy_tests PRIVATE isac_api isac_dds isac_scripted isac_digest isac_test_support GTest::gtest_main)
    add_dependencies(api_policy_tests isac-twin isac-agent isac)
    isac_project_target(api_policy_tests)
    gtest_discover_tests(api_policy_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endif()
  if(ISAC_WITH_TORCH)
    # Jobs end to end: a real isac-twin --http running the real isac train and isac eval.
    add_executable(api_twin_jobs_tests twin_jobs_test.cpp)
    target_compile_definitions(api_twin_jobs_tests PRIVATE
      ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
      ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
      ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
    target_link_libraries(api_twin_jobs_tests PRIVATE isac_api isac_dds isac_scripted isac_test_support GTest::gtest_main)
    add_dependencies(api_twin_jobs_tests isac-twin isac-agent isac)
    isac_project_target(api_twin_jobs_tests)
    gtest_discover_tests(api_twin_jobs_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240)
  endif()
  # A real isac-twin --http under 64 stream clients, readers and control commands.
  add_executable(api_twin_stream_tests twin_stream_test.cpp)
  target_compile_definitions(api_twin_stream_tests PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>")
  target_link_libraries(api_twin_stream_tests PRIVATE isac_twin_api isac_wire isac_scripted isac_test_support GTest::gtest_main)
  add_dependencies(api_twin_stream_tests isac-twin isac-agent)
  isac_project_target(api_twin_stream_tests)
  gtest_discover_tests(api_twin_stream_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 400)
endif()
