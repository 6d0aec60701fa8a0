# isac_api: the twin's HTTP/JSON API (cpp-httplib, nlohmann-json; no Torch, no DDS). It talks
# to the twin through TwinControl and RunHistory only; docs/openapi.json is compiled in.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# docs/openapi.json as a C++ string (reconfigured when the document changes).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/docs/openapi.json")
file(READ "${CMAKE_SOURCE_DIR}/docs/openapi.json" ISAC_OPENAPI_TEXT)
configure_file(openapi_document.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp" @ONLY)

add_library(isac_api STATIC server.cpp commands.cpp connection_gate.cpp request_checks.cpp worker_pool.cpp metrics_format.cpp
  http_util.cpp job_routes.cpp policy_routes.cpp stream_routes.cpp event_hub.cpp problem.cpp run_history.cpp
  scenario_catalog.cpp static_files.cpp "${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp")
target_link_libraries(isac_api PUBLIC nlohmann_json::nlohmann_json PkgConfig::HTTPLIB isac_job_control isac_cli isac_scenario isac_sim
                                      isac_process Threads::Threads)
isac_project_target(isac_api)
