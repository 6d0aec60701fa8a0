# The container files' cheap checks (docker/, docs/deploy.md "Containers"); the full container
# test is scripts/test-containers, a separate command. Exit 77 = skipped.
foreach(check copy-sources base-image compose entrypoint runtime)
  string(REPLACE "-" "_" name "${check}")
  add_test(NAME ContainerFiles.${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_container_files.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${check})
  set_tests_properties(ContainerFiles.${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
# The staging test reads the programs this build makes.
set_tests_properties(ContainerFiles.runtime PROPERTIES RESOURCE_LOCK container_stage)
