# isac_job_control: the job interface (JobControl), its requests, views and refusals, and the
# views' JSON; what services/api serves and isac_jobs implements. No httplib, no store.
add_library(isac_job_control STATIC job_control.cpp)
target_link_libraries(isac_job_control PUBLIC nlohmann_json::nlohmann_json)
isac_project_target(isac_job_control)

# isac_jobs: the twin's training and evaluation jobs (JobControl) as `isac train` /
# `isac eval` child processes, followed through their logs into the store. No Torch, no DDS, no HTTP.
add_library(isac_jobs STATIC job_runner.cpp checkpoint_reference.cpp child_process.cpp job_files.cpp)
target_link_libraries(isac_jobs PUBLIC isac_job_control isac_store isac_sim PRIVATE isac_scenario isac_scripted Threads::Threads)
isac_project_target(isac_jobs)
