# isac_test_support: the tests' own helpers (eventually.hpp's bounded waits, json_schema.hpp),
# header-only, and the process spawner and domain lock they share with the benchmarks
# (services/process).
add_library(isac_test_support INTERFACE)
target_link_libraries(isac_test_support INTERFACE isac_process)
