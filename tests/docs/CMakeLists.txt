# The examples of docs/cli.md, run with the built binaries and compared with what the doc
# shows (the convention is in tests/docs/doc_examples.hpp), and the relative links of every doc.
add_executable(doc_examples_tests doc_examples.cpp doc_examples_test.cpp doc_links_test.cpp)
target_compile_definitions(doc_examples_tests PRIVATE
  ISAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}" ISAC_BIN="$<TARGET_FILE:isac>")
target_link_libraries(doc_examples_tests PRIVATE GTest::gtest_main)
add_dependencies(doc_examples_tests isac)
isac_project_target(doc_examples_tests)
gtest_discover_tests(doc_examples_tests DISCOVERY_TIMEOUT 60)
