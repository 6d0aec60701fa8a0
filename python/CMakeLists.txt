# The `isac_twin` Python package (docs/python.md): the pure-Python modules of python/isac_twin
# plus two pybind11 extensions, copied into build/python/isac_twin so that
# `PYTHONPATH=build/python /usr/bin/python3 -c "import isac_twin"` works, and installed into
# the interpreter's dist-packages by `cmake --install`.
#   _core:   the world model (VectorEnv), the scripted baselines, config overrides. No Torch.
#   _policy: the shipped learned policies (agents/policy, LibTorch); imported only when used.
set(ISAC_PYTHON_DIR "${CMAKE_BINARY_DIR}/python" CACHE INTERNAL "")
set(ISAC_PYTHON_PACKAGE_DIR "${ISAC_PYTHON_DIR}/isac_twin")

# The extensions are shared objects: the static libraries they link must be position
# independent. -fno-semantic-interposition keeps GCC inlining their exported functions as it
# does without -fPIC (the same code, so `isac bench sim` and VectorEnv run the same machine code).
set(isac_python_libraries isac_sim isac_scripted isac_cli isac_scenario isac_policy_config isac_train_config)
if(TARGET isac_policy)
  list(APPEND isac_python_libraries isac_policy)
endif()
foreach(lib IN LISTS isac_python_libraries)
  set_target_properties(${lib} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${lib} PRIVATE -fno-semantic-interposition)
endforeach()

# What both extensions share: the stepping pool, the controllers, the config overrides.
add_library(isac_python_common STATIC src/vector_env.cpp src/controllers.cpp src/overrides.cpp)
set_target_properties(isac_python_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(isac_python_common PUBLIC isac_cli isac_scenario isac_scripted isac_sim Threads::Threads)
isac_project_target(isac_python_common)

pybind11_add_module(isac_py_core MODULE src/core_module.cpp)
set_target_properties(isac_py_core PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY "${ISAC_PYTHON_PACKAGE_DIR}")
target_link_libraries(isac_py_core PRIVATE isac_python_common)
isac_project_target(isac_py_core)

# The pure-Python files, copied at build time (a change to one is picked up by the next build).
file(GLOB isac_python_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/isac_twin/*.py")
set(isac_python_copies "")
foreach(src IN LISTS isac_python_sources)
  get_filename_component(name "${src}" NAME)
  add_custom_command(OUTPUT "${ISAC_PYTHON_PACKAGE_DIR}/${name}" COMMAND ${CMAKE_COMMAND} -E copy "${src}"
                     "${ISAC_PYTHON_PACKAGE_DIR}/${name}" DEPENDS "${src}" COMMENT "python: ${name}")
  list(APPEND isac_python_copies "${ISAC_PYTHON_PACKAGE_DIR}/${name}")
endforeach()
add_custom_target(isac_py_files ALL DEPENDS ${isac_python_copies})
add_dependencies(isac_py_core isac_py_files)

set(isac_python_targets isac_py_core)
if(TARGET isac_policy)
  pybind11_add_module(isac_py_policy MODULE src/policy_module.cpp)
  set_target_properties(isac_py_policy PROPERTIES OUTPUT_NAME _policy LIBRARY_OUTPUT_DIRECTORY
                                                                        "${ISAC_PYTHON_PACKAGE_DIR}")
  target_link_libraries(isac_py_policy PRIVATE isac_python_common isac_policy)
  isac_project_target(isac_py_policy)
  list(APPEND isac_python_targets isac_py_policy)
endif()

# `cmake --install build` puts the package into the Debian interpreter's dist-packages under the
# install prefix: /usr/local/lib/python3.X/dist-packages (the default prefix) or, with
# --prefix /usr, /usr/lib/python3/dist-packages; both are on /usr/bin/python3's sys.path.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(isac_python_default_dir "lib/python3/dist-packages")
else()
  set(isac_python_default_dir "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages")
endif()
set(ISAC_PYTHON_INSTALL_DIR "${isac_python_default_dir}" CACHE PATH "Where cmake --install puts the isac_twin package")
install(TARGETS ${isac_python_targets} LIBRARY DESTINATION "${ISAC_PYTHON_INSTALL_DIR}/isac_twin")
install(FILES ${isac_python_sources} DESTINATION "${ISAC_PYTHON_INSTALL_DIR}/isac_twin")
