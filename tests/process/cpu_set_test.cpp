// CPU lists as taskset writes them, and pinning a thread to one (services/process/cpu_set.hpp).
#include "services/process/cpu_set.hpp"

#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>

namespace {

using isac::process::CpuList;

// The message `f` throws as std::invalid_argument ("" when it throws nothing).
template <typename F>
std::string refusal(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(CpuSet, ListsAreParsedSortedOnceAndWrittenBackShortest) {
  EXPECT_EQ(isac::process::parse_cpu_list("0"), (CpuList{0}));
  EXPECT_EQ(isac::process::parse_cpu_list("3,1-2,6,2"), (CpuList{1, 2, 3, 6}));
  EXPECT_EQ(isac::process::cpu_list_text({0, 1, 2, 4, 6, 7}), "0-2,4,6-7");
  EXPECT_EQ(isac::process::cpu_list_text({}), "");
  EXPECT_EQ(isac::process::cpu_list_text(isac::process::parse_cpu_list("1023")), "1023");
}

TEST(CpuSet, BadListsAreRefusedNamingThePartAndTheSyntax) {
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list(""); }).find("expected ids and ranges"), std::string::npos);
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list("0,x"); }).find("\"x\" is not a CPU id in [0, 1023]"),
            std::string::npos);
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list("1,"); }).find("\"\" is not a CPU id"), std::string::npos);
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list("1024"); }).find("\"1024\""), std::string::npos);
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list("-1"); }).find("is not a CPU id"), std::string::npos);
  EXPECT_NE(refusal([] { isac::process::parse_cpu_list("3-1"); }).find("range \"3-1\" ends before it starts"),
            std::string::npos);
}

TEST(CpuSet, APinnedThreadRunsOnItsCpusAndItsChildThreadsInheritThem) {
  const CpuList allowed = isac::process::thread_cpus();
  ASSERT_FALSE(allowed.empty());
  const CpuList one{allowed.back()};
  std::thread t([&] {
    EXPECT_EQ(isac::process::pin_this_thread(one), "");
    EXPECT_EQ(isac::process::thread_cpus(), one);
    CpuList inherited;
    std::thread child([&] { inherited = isac::process::thread_cpus(); });
    child.join();
    EXPECT_EQ(inherited, one);
  });
  t.join();
  // The calling thread kept its own set.
  EXPECT_EQ(isac::process::thread_cpus(), allowed);
  EXPECT_EQ(isac::process::pin_this_thread({}), "");
  EXPECT_EQ(isac::process::thread_cpus(), allowed);
}

TEST(CpuSet, CpusOutsideTheAllowedSetAreNamedWithTheAllowedOnes) {
  const CpuList allowed = isac::process::thread_cpus();
  EXPECT_EQ(refusal([&] { isac::process::check_cpus_allowed(allowed); }), "");
  const std::string message = refusal([] { isac::process::check_cpus_allowed({1023}); });
  EXPECT_EQ(message,
            "CPU 1023 is not one this process may run on (allowed: " + isac::process::cpu_list_text(allowed) + ")");
  EXPECT_EQ(isac::process::allowed_cpu_list(isac::process::cpu_list_text(allowed)), allowed);
  EXPECT_EQ(refusal([] { isac::process::allowed_cpu_list("1023"); }), message);
  EXPECT_NE(refusal([] { isac::process::allowed_cpu_list("x"); }).find("\"x\" is not a CPU id"), std::string::npos);
  EXPECT_EQ(isac::process::cpus_other_than(allowed), CpuList{});
  EXPECT_EQ(isac::process::cpus_other_than({}), allowed);
  if (allowed.size() >= 2) {
    EXPECT_EQ(isac::process::cpus_other_than({allowed.front()}), CpuList(allowed.begin() + 1, allowed.end()));
  }
}

}  // namespace
