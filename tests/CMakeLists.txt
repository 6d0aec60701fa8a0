# The GoogleTest suite, mirroring the source tree.

# A test that runs the programs as real processes: the folders it reads and the programs it
# starts as compile definitions (ISAC_CONFIG_DIR, ISAC_SOURCE_DIR, ISAC_TWIN_EXE, ISAC_AGENT_EXE,
# ISAC_CLI_EXE), the programs built before it. DDS builds only.
function(isac_program_test target)
  target_compile_definitions(${target} PRIVATE
    ISAC_CONFIG_DIR="${ISAC_CONFIG_DIR}"
    ISAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    ISAC_TWIN_EXE="$<TARGET_FILE:isac-twin>"
    ISAC_AGENT_EXE="$<TARGET_FILE:isac-agent>"
    ISAC_CLI_EXE="$<TARGET_FILE:isac>")
  add_dependencies(${target} isac-twin isac-agent isac)
endfunction()

add_subdirectory(support)
add_subdirectory(cli)
add_subdirectory(scenario)
add_subdirectory(process)
add_subdirectory(api)
add_subdirectory(sim)
add_subdirectory(scripted)
add_subdirectory(report)
add_subdirectory(store)
add_subdirectory(digest)
add_subdirectory(jobs)
add_subdirectory(tools)
add_subdirectory(docs)
if(ISAC_WITH_TORCH)
  add_subdirectory(policy)
  add_subdirectory(train)
endif()
if(ISAC_WITH_DDS)
  add_subdirectory(dds)
  add_subdirectory(twin)
  add_subdirectory(uav)
  add_subdirectory(deploy)
endif()
add_subdirectory(web)
# The isac_twin Python package (pytest through CTest), when it is built.
if(TARGET isac_py_core)
  add_subdirectory(python)
endif()
# docker/: the container files' cheap checks (scripts/test-containers is the full test).
add_subdirectory(containers)

# The arrows between modules hold: includes and link closures (tests/layers.cmake).
include(${CMAKE_CURRENT_SOURCE_DIR}/layers.cmake)

# Every C++ source matches .clang-format (scripts/format --check).
add_test(NAME SourceFormat.MatchesClangFormat COMMAND ${CMAKE_SOURCE_DIR}/scripts/format --check)
