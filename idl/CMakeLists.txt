# isac_idl: the DDS types, generated from isac.idl by fastddsgen at build time into the build
# tree (its output changes on every run, so it is never committed; no warnings flags on it).
# isac_dds: the hand-written contract around them: topic names, QoS defaults matching
# config/qos/isac.xml, the loopback-only participant, counting listeners, JSON, signals.
if(NOT ISAC_WITH_DDS)
  return()
endif()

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
# types' TypeObjects; isac_dds registers them when it creates a participant.
add_library(isac_idl STATIC
  "${ISAC_IDL_GEN_DIR}/isac.cxx" "${ISAC_IDL_GEN_DIR}/isacPubSubTypes.cxx" "${ISAC_IDL_GEN_DIR}/isacTypeObject.cxx")
# SYSTEM: project code that includes the generated headers keeps -Werror without their warnings.
target_include_directories(isac_idl SYSTEM PUBLIC "${ISAC_IDL_GEN_ROOT}")
target_link_libraries(isac_idl PUBLIC fastrtps fastcdr)
set_target_properties(isac_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(isac_dds STATIC
  isac_dds/participant.cpp isac_dds/qos.cpp isac_dds/health.cpp isac_dds/json.cpp isac_dds/stop_signal.cpp)
target_include_directories(isac_dds PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(isac_dds PUBLIC ISAC_QOS_PROFILES_FILE="${ISAC_CONFIG_DIR}/qos/isac.xml")
target_link_libraries(isac_dds PUBLIC isac_idl nlohmann_json::nlohmann_json Threads::Threads)
isac_project_target(isac_dds)
