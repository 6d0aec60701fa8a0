# The Python package's tests (pytest, Debian's python3-pytest) against build/python, one CTest
# test per file so that `ctest -j` runs them side by side. Programs come in the environment.
set(isac_pytest_env
    "PYTHONPATH=${ISAC_PYTHON_DIR}"
    "ISAC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
    "ISAC_BUILD_DIR=${CMAKE_BINARY_DIR}"
    "ISAC_CONFIG_DIR=${ISAC_CONFIG_DIR}"
    "ISAC_CLI_EXE=$<TARGET_FILE:isac>"
    "ISAC_CMAKE=${CMAKE_COMMAND}")
if(TARGET isac-twin AND TARGET isac-agent)
  list(APPEND isac_pytest_env "ISAC_TWIN_EXE=$<TARGET_FILE:isac-twin>" "ISAC_AGENT_EXE=$<TARGET_FILE:isac-agent>")
endif()
set(isac_pytest_files test_import test_vector_env test_parallel_env test_evaluate test_client test_examples
                      test_install)
foreach(name IN LISTS isac_pytest_files)
  add_test(NAME Python.${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/${name}.py
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(Python.${name} PROPERTIES ENVIRONMENT "${isac_pytest_env}" TIMEOUT 300)
endforeach()
# The policy and evaluation tests need the LibTorch extension.
if(NOT TARGET isac_py_policy)
  set_tests_properties(Python.test_evaluate Python.test_examples Python.test_import PROPERTIES DISABLED ON)
endif()

# The C++ side of the package: the stepping pool of VectorEnv (GoogleTest).
add_executable(python_src_tests step_pool_test.cpp)
target_link_libraries(python_src_tests PRIVATE isac_python_common GTest::gtest_main)
isac_project_target(python_src_tests)
gtest_discover_tests(python_src_tests DISCOVERY_TIMEOUT 60)
