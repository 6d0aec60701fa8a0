# isac_idl: the DDS types, generated from isac.idl by fastddsgen at build time into the build
# tree (its output changes on every run, so it is never committed; no warnings flags on it).
# The hand-written glue around them is services/dds.

find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(ISAC_IDL_GEN_ROOT "${CMAKE_CURRENT_BINARY_DIR}/gen")
set(ISAC_IDL_GEN_DIR "${ISAC_IDL_GEN_ROOT}/isac_idl")
set(ISAC_IDL_TMP_DIR "${CMAKE_CURRENT_BINARY_DIR}/fastddsgen_tmp")
set(ISAC_IDL_OUTPUTS
  "${ISAC_IDL_GEN_DIR}/isac.h" "${ISAC_IDL_GEN_DIR}/isac.cxx"
  "${ISAC_IDL_GEN_DIR}/isacPubSubTypes.h" "${ISAC_IDL_GEN_DIR}/isacPubSubTypes.cxx"
  "${ISAC_IDL_GEN_DIR}/isacTypeObject.h" "${ISAC_IDL_GEN_DIR}/isacTypeObject.cxx")
add_custom_command(
  OUTPUT ${ISAC_IDL_OUTPUTS}
  COMMAND ${CMAKE_COMMAND} -E make_directory "${ISAC_IDL_GEN_DIR}" "${ISAC_IDL_TMP_DIR}"
  COMMAND ${FASTDDSGEN} -replace -typeobject -d "${ISAC_IDL_GEN_DIR}" -t "${ISAC_IDL_TMP_DIR}"
          "${CMAKE_CURRENT_SOURCE_DIR}/isac.idl"
  COMMAND ${CMAKE_COMMAND} -DGENERATED=${ISAC_IDL_GEN_DIR}/isac.cxx
          -P "${CMAKE_CURRENT_SOURCE_DIR}/register_types_once.cmake"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/isac.idl" "${CMAKE_CURRENT_SOURCE_DIR}/register_types_once.cmake"
  COMMENT "fastddsgen: generating the DDS types of idl/isac.idl"
  VERBATIM)

# -typeobject: DDS-SQL content filters and introspection tools (Fast DDS Monitor) need the
# types' TypeObjects; services/dds registers them when it creates a participant.
add_library(isac_idl STATIC
  "${ISAC_IDL_GEN_DIR}/isac.cxx" "${ISAC_IDL_GEN_DIR}/isacPubSubTypes.cxx" "${ISAC_IDL_GEN_DIR}/isacTypeObject.cxx")
# SYSTEM: project code that includes the generated headers keeps -Werror without their warnings.
target_include_directories(isac_idl SYSTEM PUBLIC "${ISAC_IDL_GEN_ROOT}")
target_link_libraries(isac_idl PUBLIC fastrtps fastcdr)
set_target_properties(isac_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
