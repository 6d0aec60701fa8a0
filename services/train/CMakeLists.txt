# isac_train: A2C training of the shared policy, its logs and checkpoints (LibTorch in
# trainer.cpp only; run.cpp and train/trainer.hpp are Torch-free).
find_package(Torch REQUIRED)
add_library(isac_train run.cpp trainer.cpp figures.cpp)
target_link_libraries(isac_train PUBLIC isac_policy isac_sim isac_scripted PRIVATE torch Threads::Threads)
isac_project_target(isac_train)
