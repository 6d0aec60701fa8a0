# isac_policy_config: the policy section's validation and the execution modes (Torch-free;
# built without LibTorch too, for services/cli's config load).
add_library(isac_policy_config STATIC policy_config.cpp)
target_link_libraries(isac_policy_config PUBLIC isac_sim)
isac_project_target(isac_policy_config)
if(NOT ISAC_WITH_TORCH)
  return()
endif()
# isac_policy: the Algorithm 1 LSTM-attention policy (LibTorch), its checkpoints and actors.
# Torch (torch/torch.h) stays in kernels.cpp, network.cpp, checkpoint.cpp and actors.cpp;
# policy_config.cpp, episodes.cpp, process_settings.cpp (ATen/Parallel.h only) and the gemm
# kernels are Torch-free, and so are policy.hpp, policy_config.hpp and process_settings.hpp.
find_package(Torch REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_library(isac_policy kernels.cpp network.cpp checkpoint.cpp actors.cpp episodes.cpp process_settings.cpp
                        gemm.cpp gemm_avx2.cpp)
# The AVX2 + FMA kernels; gemm.cpp calls them only on CPUs that have both.
set_source_files_properties(gemm_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
target_link_libraries(isac_policy PUBLIC isac_policy_config isac_sim PRIVATE torch Eigen3::Eigen)
isac_project_target(isac_policy)
