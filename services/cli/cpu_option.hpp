// The CPU-list options of the programs (isac-twin --api-cpus/--loop-cpus, api_bench's): a list
// as taskset writes it, each CPU one this process may run on (services/process/cpu_set.hpp).
#pragma once

#include <string>

#include "services/cli/args.hpp"
#include "services/process/cpu_set.hpp"

namespace isac::cli {

// The CPU list of option `name` (empty when it is not given); throws a UsageError naming the
// option, its value and what is wrong ("--api-cpus = 7: CPU 7 is not one this process may run
// on (allowed: 0-1)").
process::CpuList cpu_option(Args& args, const std::string& name);

}  // namespace isac::cli
