# isac_train: A2C training of the shared policy, its logs and checkpoints, and the training
# runs of `isac figures` (LibTorch in trainer.cpp only; every other file is Torch-free).
find_package(Torch REQUIRED)
add_library(isac_train train_config.cpp epoch_stats.cpp reward_shaping.cpp returns.cpp run.cpp trainer.cpp
                       figures.cpp)
target_link_libraries(isac_train PUBLIC isac_policy isac_sim isac_scripted PRIVATE isac_report torch Threads::Threads)
isac_project_target(isac_train)
