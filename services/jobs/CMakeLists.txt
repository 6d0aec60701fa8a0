# isac_jobs: the twin's training and evaluation jobs (api::JobControl) as `isac train` /
# `isac eval` child processes, followed through their logs into the store. No Torch, no DDS.
add_library(isac_jobs STATIC job_runner.cpp checkpoint_reference.cpp child_process.cpp job_files.cpp)
target_link_libraries(isac_jobs PUBLIC isac_api isac_store isac_cli isac_sim PRIVATE isac_scripted Threads::Threads)
isac_project_target(isac_jobs)
