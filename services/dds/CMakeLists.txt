# isac_dds: the hand-written DDS glue around idl/'s generated types: topic names, QoS
# defaults matching config/qos/isac.xml, the loopback-only participant, counting listeners,
# the counters table, JSON conversions, the stop signal.
add_library(isac_dds STATIC participant.cpp qos.cpp health.cpp counters.cpp json.cpp stop_signal.cpp security.cpp)
target_link_libraries(isac_dds PUBLIC isac_idl nlohmann_json::nlohmann_json Threads::Threads)
isac_project_target(isac_dds)

# isac_wire: world model <-> DDS samples, shared by the twin and the agent.
add_library(isac_wire STATIC wire.cpp)
target_link_libraries(isac_wire PUBLIC isac_sim isac_idl)
isac_project_target(isac_wire)
