// Process settings: the process-wide knobs of a program that trains or runs the policy
// (Torch intra-op threads, the gemm thread pool, glibc keeping freed memory). Libraries never
// set them: each program's main() (or command) applies them once, before building trainers or
// actors, so trainers built at the same time cannot change each other's settings. No Torch.
#pragma once

namespace isac::policy {

// Sets the number of Torch intra-op threads (training and inference are deterministic for a
// given seed and thread count).
void set_torch_threads(int threads);

// Makes glibc keep freed memory in the heap instead of returning large blocks to the system.
void keep_freed_memory();

// Lets Torch's vectorised kernels (the LSTM's sigmoid when acting) use AVX-512 on a CPU that
// has AVX-512 F, BW, DQ and VL, as ATEN_CPU_CAPABILITY=avx512 does (Torch 1.13 keeps them
// opt-in; its default there is AVX2). Same results as the AVX2 kernels (Sleef's exp of the same
// accuracy lane by lane; docs/scale.md), less time per decision. Call before the first Torch
// operation; an ATEN_CPU_CAPABILITY the user set is kept. Returns whether AVX-512 is chosen.
bool prefer_avx512_kernels();

// What a training program applies: set_torch_threads(torch_threads),
// set_gemm_threads(gemm_threads) and keep_freed_memory().
void apply_training_settings(int torch_threads, int gemm_threads);

}  // namespace isac::policy
