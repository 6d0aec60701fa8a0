# isac_process: what the benchmarks and the tests that run the programs share: a process
# spawner and the per-id lock that keeps two runs off one DDS domain (POSIX only); and the CPU
# sets (cpu_set.hpp) the twin, its API and its jobs are placed on.
add_library(isac_process STATIC spawn.cpp cpu_set.cpp)
isac_project_target(isac_process)
