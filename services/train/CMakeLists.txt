# isac_train_config: the train section's option table and validation (Torch-free; built
# without LibTorch too, for services/cli's config load).
add_library(isac_train_config STATIC train_config.cpp)
target_link_libraries(isac_train_config PUBLIC isac_policy_config isac_sim)
isac_project_target(isac_train_config)
if(NOT ISAC_WITH_TORCH)
  return()
endif()
# isac_train: A2C / PPO / MAPPO training of the shared policy, its logs and checkpoints, and the
# training runs of `isac figures`, and data-parallel training over c10d's Gloo (LibTorch in
# trainer.cpp: the network, update and checkpoints, mappo.cpp: MAPPO's critic and update, and
# distributed.cpp only, c10d in distributed.cpp only; every other file, rollout.cpp,
# global_state.cpp and train_bench.cpp included, is Torch-free).
find_package(Torch REQUIRED)
add_library(isac_train epoch_stats.cpp reward_shaping.cpp returns.cpp rollout.cpp run.cpp teacher.cpp trainer.cpp
                       mappo.cpp global_state.cpp
                       train_bench.cpp figures.cpp dist_options.cpp distributed.cpp)
# Debian's libtorch declares ProcessGroupGloo behind USE_C10D_GLOO; its header needs libgloo-dev's.
find_path(ISAC_GLOO_INCLUDE_DIR gloo/rendezvous/store.h)
if(NOT ISAC_GLOO_INCLUDE_DIR)
  message(FATAL_ERROR "gloo/rendezvous/store.h not found: install libgloo-dev (scripts/setup) for data-parallel training")
endif()
set_source_files_properties(distributed.cpp PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
# isac figures' figures and targets scenarios (Torch-free, beside figures.cpp).
target_sources(isac_train PRIVATE figures_scenarios.cpp)
target_link_libraries(isac_train PUBLIC isac_train_config isac_policy isac_sim isac_scripted PRIVATE isac_report torch
                                                                                                     Threads::Threads)
isac_project_target(isac_train)
