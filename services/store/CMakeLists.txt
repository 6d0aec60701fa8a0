# isac_store: the embedded store (SQLite, WAL) of isac-twin: runs, episodes with their results,
# training jobs and their curves, the API's scenario changes. SQL appears only here.
find_package(SQLite3 REQUIRED)
add_library(isac_store STATIC episode_fields.cpp records.cpp store.cpp store_jobs.cpp)
target_link_libraries(isac_store PUBLIC isac_sim nlohmann_json::nlohmann_json PRIVATE SQLite::SQLite3 Threads::Threads)
isac_project_target(isac_store)
