# The link closure of the libraries and programs scripts/check-layers judges (Layers.* tests):
# every library each reaches through target_link_libraries, PUBLIC or PRIVATE, written one
# target a line to ${CMAKE_BINARY_DIR}/tests/layers_links.txt at configure time.
function(isac_link_closure target out_var)
  set(seen "")
  set(queue "${target}")
  while(queue)
    list(POP_FRONT queue current)
    if(NOT TARGET "${current}")
      continue()
    endif()
    get_target_property(direct "${current}" LINK_LIBRARIES)
    get_target_property(interface "${current}" INTERFACE_LINK_LIBRARIES)
    foreach(dep IN LISTS direct interface)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" dep "${dep}")
      if(dep AND NOT dep MATCHES "NOTFOUND$" AND NOT dep MATCHES "^\\$<" AND NOT dep IN_LIST seen)
        list(APPEND seen "${dep}")
        list(APPEND queue "${dep}")
      endif()
    endforeach()
  endwhile()
  list(SORT seen)
  set(${out_var} "${seen}" PARENT_SCOPE)
endfunction()

set(isac_layers_text "")
foreach(target isac_cli isac_scenario isac_jobs isac_job_control isac_api isac_policy_config isac_policy isac_sim
               isac_scripted isac_process isac_test_support twin_latency api_bench)
  if(TARGET ${target})
    isac_link_closure(${target} closure)
    list(JOIN closure " " closure_text)
    string(APPEND isac_layers_text "${target}: ${closure_text}\n")
  endif()
endforeach()
file(WRITE "${CMAKE_BINARY_DIR}/tests/layers_links.txt" "${isac_layers_text}")

# Which folders include which (source files) and which libraries each reaches (the closure above).
add_test(NAME Layers.IncludesAndLinks
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers --links ${CMAKE_BINARY_DIR}/tests/layers_links.txt)
