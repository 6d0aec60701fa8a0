// CpuSet: which CPUs a thread may run on, as Linux's taskset and cpusets write them ("0",
// "0,2", "1-3,6"). The twin puts its HTTP API, the API's threads and its training jobs on one
// set and the lockstep loop on another (--api-cpus, --loop-cpus: docs/api.md), so that on a
// small machine a client that reads the API hard takes CPU time only where the loop is not.
// A thread's set is inherited by the threads and processes it starts afterwards.
#pragma once

#include <string>
#include <vector>

#include <sys/types.h>

namespace isac::process {

// CPU ids in increasing order, each once.
using CpuList = std::vector<int>;

// Parses "0", "0,2", "1-3,6" (ids 0..1023); throws std::invalid_argument saying which part is
// bad and what is expected.
CpuList parse_cpu_list(const std::string& text);

// The same list written back in the shortest such form ("0-1,4"); "" for an empty list.
std::string cpu_list_text(const CpuList& cpus);

// The CPUs thread `tid` of this process may run on (0: the calling thread); empty when unknown.
CpuList thread_cpus(pid_t tid = 0);

// Checks that every CPU of `cpus` is one the calling thread may run on now; throws
// std::invalid_argument naming the CPUs that are not and the allowed ones.
void check_cpus_allowed(const CpuList& cpus);

// parse_cpu_list, then check_cpus_allowed: a list of CPUs this process may run on (the
// --api-cpus and --loop-cpus options).
CpuList allowed_cpu_list(const std::string& text);

// Restricts the calling thread (and what it starts from now on) to `cpus`; "" when done, else
// why not. An empty list changes nothing.
std::string pin_this_thread(const CpuList& cpus);

// The allowed CPUs of the calling thread that are not in `taken` (the loop's share when the API
// takes `taken`); empty when none are left.
CpuList cpus_other_than(const CpuList& taken);

}  // namespace isac::process
