# isac_sim: the world model and the episode runner every controller plays on. No Torch, no DDS,
# no HTTP.
add_library(isac_sim
  json_reader.cpp config.cpp config_params.cpp rng.cpp fast_math.cpp fast_math_avx512.cpp sensing.cpp sensing_avx512.cpp radio.cpp radio_avx512.cpp world.cpp targets.cpp observe.cpp snapshot.cpp episode_stats.cpp
  throughput.cpp memory_budget.cpp runner.cpp)
target_link_libraries(isac_sim PUBLIC nlohmann_json::nlohmann_json)
isac_project_target(isac_sim)
# Called only where the CPU has AVX-512 (sensing.cpp, fast_math.cpp and radio.cpp check at run
# time); no contraction into FMA, so its products are the portable code's bits.
set_source_files_properties(sensing_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512vl;-ffp-contract=off")
set_source_files_properties(fast_math_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512vl;-ffp-contract=off")
set_source_files_properties(radio_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512vl;-ffp-contract=off")
