# Run after fastddsgen: its generated default constructors each call registerisacTypes(),
# which adds every TypeObject to Fast DDS's TypeObjectFactory again (about 40 string-keyed map
# operations). Samples are constructed per callback and per list element, so this was the
# largest CPU cost of an agent in steady state (perf: TypeObjectFactory and TypeIdentifier
# symbols on top). The types are registered once per process instead; isac_dds also
# registers them when it creates a participant.
file(READ "${GENERATED}" text)
string(REPLACE "    registerisacTypes();\n"
               "    static const bool isac_types_registered = (registerisacTypes(), true);\n    (void)isac_types_registered;\n"
               patched "${text}")
if(patched STREQUAL text)
  message(FATAL_ERROR "register_types_once: no registerisacTypes() call found in ${GENERATED}")
endif()
file(WRITE "${GENERATED}" "${patched}")
