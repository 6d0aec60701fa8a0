// RunBudget: the memory a twin run takes, DDS side included (endpoints, samples, histories of
// every UAV's topics, the agents' answers), so that a scenario the twin cannot hold is refused
// (PUT /api/v1/scenario: 422 naming the figure and the limit; a run about to start: an error
// naming both, and the twin plays the scenario before it again) instead of ending the process
// in std::bad_alloc or in Fast DDS, which terminates when it cannot create a thread. Both fits
// are to real runs (isac-twin --episodes 1 with one greedy agent, paper scenario, docs/scale.md):
// peak resident memory M = 100: 384 MB, M = 300: 1,130 MB, M = 1000: 4,044 MB; address space
// (VmPeak) M = 5: 441 MB, M = 100: 856 MB, M = 300: 1,757 MB, M = 1000: 5,240 MB without
// --http (--http maps about 810 MiB more before the first run: its threads' stacks).
#pragma once

#include <string>

namespace isac::sim {
struct Model;
}

namespace isac::twin {

// Peak resident bytes of a twin run of `model`: 27 MB + 3.62 MB x M + 498 B x M^2 (the fit
// above; M^2: every UAV's sample carries the others' messages) plus the world's arrays.
double twin_run_bytes(const sim::Model& model);

// Address space a twin run of `model` adds to the process (thread stacks, allocator arenas and
// Fast DDS's pools are mapped before they are touched, so this runs ahead of twin_run_bytes):
// 393 MB + 4.40 MB x M + 533 B x M^2 plus the world's arrays.
double twin_run_address_bytes(const sim::Model& model);

// What this process holds now (/proc/self/status: VmRSS, VmSize), bytes; 0 where unreadable.
struct ProcessMemory {
  double resident_bytes = 0;
  double address_space_bytes = 0;
};
ProcessMemory process_memory();

// Most bytes one state (GET /api/v1/state, one stream event) may have: 16 MiB.
inline constexpr double kMaxStateBytes = 16.0 * 1024 * 1024;

// Bytes of one state's JSON text: 2.8 kB + 177 B per target (measured at M = 5: q = 100:
// 20,527 B, q = 10,000: 1,774,618 B; the per-UAV part is not in it).
double state_bytes(const sim::Model& model);

// Throws api::ScenarioTooLarge naming targets.count when state_bytes(model) exceeds
// kMaxStateBytes (q = 10^6 made every state 179 MB), else when twin_run_bytes(model) exceeds sim::memory_limit()
// or process_address_bytes(model) the address-space limit:
// "uav.count = 1000: a twin run needs about 4.3 GiB (DDS endpoints, samples and histories of 1000 UAVs, and the world's
// arrays); this process may use 2.0 GiB (RLIMIT_AS)".
void check_twin_run_fits(const sim::Model& model);

// The address space this process held when it first asked (play_runs asks before its first
// run, so: the libraries, the HTTP side's thread stacks), bytes; later calls return the same.
double base_address_space_bytes();

// Address space a process running a twin run of `model` may map: base_address_space_bytes(),
// the run (twin_run_address_bytes), and 256 MiB for glibc's malloc arenas (64 MiB each, which
// threads reserve as they first allocate; they stay mapped after a run and the next run reuses
// them). Measured with --http on two cores, the real VmPeak was 5-15 % below this: M = 100
// 1.63 GiB (this: 1.86), M = 300 2.47 GiB (2.71), M = 1000 5.76 GiB (6.03).
double process_address_bytes(const sim::Model& model);

// The check just before a run starts, with what the process holds now (its HTTP side, the
// store, the heap the last run left): throws api::ScenarioTooLarge naming uav.count when
// resident now + twin_run_bytes exceeds sim::memory_limit(), or process_address_bytes exceeds
// the address-space limit (ulimit -v, ulimit -d) where one is set.
void check_twin_run_fits_now(const sim::Model& model);

}  // namespace isac::twin
