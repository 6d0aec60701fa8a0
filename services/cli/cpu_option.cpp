#include "services/cli/cpu_option.hpp"

#include <stdexcept>

namespace isac::cli {

process::CpuList cpu_option(Args& args, const std::string& name) {
  const std::string text = args.text_or(name, "");
  if (text.empty()) return {};
  try {
    process::CpuList cpus = process::parse_cpu_list(text);
    process::check_cpus_allowed(cpus);
    return cpus;
  } catch (const std::invalid_argument& e) {
    throw UsageError(name + " = " + text + ": " + e.what());
  }
}

}  // namespace isac::cli
