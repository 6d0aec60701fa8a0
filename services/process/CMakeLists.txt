# isac_process: what the benchmarks and the tests that run the programs share: a process
# spawner and the per-id lock that keeps two runs off one DDS domain (POSIX only).
add_library(isac_process STATIC spawn.cpp)
isac_project_target(isac_process)
