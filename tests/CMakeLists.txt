# The GoogleTest suite, mirroring the source tree.
add_subdirectory(sim)
foreach(dir scripted tools policy train twin uav)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
