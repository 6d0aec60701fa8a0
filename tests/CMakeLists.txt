# The GoogleTest suite, mirroring the source tree.
add_subdirectory(support)
add_subdirectory(cli)
add_subdirectory(api)
add_subdirectory(sim)
add_subdirectory(scripted)
add_subdirectory(report)
add_subdirectory(tools)
add_subdirectory(docs)
if(ISAC_WITH_TORCH)
  add_subdirectory(policy)
  add_subdirectory(train)
endif()
if(ISAC_WITH_DDS)
  add_subdirectory(twin)
endif()

# Every C++ source matches .clang-format (scripts/format --check).
add_test(NAME SourceFormat.MatchesClangFormat COMMAND ${CMAKE_SOURCE_DIR}/scripts/format --check)
