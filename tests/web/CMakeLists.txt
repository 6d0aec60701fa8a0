# The dashboard in a real browser (web/tests/dashboard.mjs, playwright-core driving Debian's
# chromium): against isac-twin --http with greedy isac-agent processes on a reserved DDS
# domain. Skipped (exit 77) when chromium or node is missing; artifacts (screenshots, frame
# times) go to build/tests/web/artifacts.
if(TARGET isac-twin AND TARGET isac-agent)
  add_test(NAME WebDashboard.InChromium
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/run_in_chromium.sh" "${CMAKE_SOURCE_DIR}" "$<TARGET_FILE:isac-twin>"
                   "$<TARGET_FILE:isac-agent>" "${CMAKE_CURRENT_BINARY_DIR}/artifacts")
  set_tests_properties(WebDashboard.InChromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
  # A page of another origin against every mutating route: each refused, the twin unchanged
  # (web/tests/cross_origin.mjs); a page of an --allow-origin origin is served.
  add_test(NAME WebCrossOrigin.InChromium
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/run_in_chromium.sh" "${CMAKE_SOURCE_DIR}" "$<TARGET_FILE:isac-twin>"
                   "$<TARGET_FILE:isac-agent>" "${CMAKE_CURRENT_BINARY_DIR}/artifacts" cross_origin.mjs)
  set_tests_properties(WebCrossOrigin.InChromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  # The episode view (web/tests/episode_view.mjs): every step in the episode chart, axes that
  # fit their ticks, the API's reward modes, the state's sensed links on the map.
  add_test(NAME WebDashboard.EpisodeView
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/run_in_chromium.sh" "${CMAKE_SOURCE_DIR}" "$<TARGET_FILE:isac-twin>"
                   "$<TARGET_FILE:isac-agent>" "${CMAKE_CURRENT_BINARY_DIR}/artifacts" episode_view.mjs)
  set_tests_properties(WebDashboard.EpisodeView PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# The server side of the page: static files and GET /api/v1/scenarios (no browser needed).
add_executable(web_serving_tests static_serving_test.cpp)
target_compile_definitions(web_serving_tests PRIVATE ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}")
target_link_libraries(web_serving_tests PRIVATE isac_api GTest::gtest_main)
isac_project_target(web_serving_tests)
gtest_discover_tests(web_serving_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
