// The memory budget: batch_state_bytes equals what make_batch_state and make_batch_actions
// allocate, and a batch that cannot fit is refused naming the fields and the memory needed.
#include "services/sim/memory_budget.hpp"

#include <string>

#include <gtest/gtest.h>
#include <sys/resource.h>

#include "services/sim/world.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

// Bytes held by a vector's elements.
template <typename Vector>
double held(const Vector& v) {
  return static_cast<double>(v.size() * sizeof(typename Vector::value_type));
}

// Bytes of every array of a batch, summed from the allocated vectors themselves.
double allocated_bytes(const BatchState& s, const BatchActions& a) {
  return held(s.step) + held(s.done) + held(s.rng) + held(s.uav_xyz) + held(s.target_xyz) + held(s.target_waypoint_xy) +
         held(s.target_speed_mps) + held(s.target_pause_s) + held(s.target_rng) + held(s.target_model) +
         held(s.target_rcs_dbsm) + held(s.bs_target_gain) + held(s.covered) + held(s.sensed_link) +
         held(s.sensed_snr_db) + held(s.sensed_count) + held(s.target_sensed_now) + held(s.tx_power_dbm) +
         held(s.transmits) + held(s.sinr_db) + held(s.shadowing_db) + held(s.link_status) + held(s.obs) +
         held(s.adapted) + held(s.metrics) + held(s.scratch_snr) + held(s.scratch_rx_mw) + held(s.scratch_senders) +
         held(a.move) + held(a.power) + held(a.message);
}

TEST(MemoryBudget, CountsEveryArrayOfTheBatch) {
  Config config = testing::paper_config();
  config.uav.count = 7;
  config.uav.q_max = 3;
  config.targets.count = 41;
  config.comm.message_size = 5;
  // All M - 1 messages per receiver, and the 2 strongest (ranking scratch, fewer slots);
  // static targets, and moving ones (their leg state and generators).
  for (const TargetMotion motion : {TargetMotion::kStatic, TargetMotion::kRandomWaypoint}) {
    config.targets.motion = motion;
    for (int max_received : {0, 2}) {
      config.comm.max_received_messages = max_received;
      const Model model = make_model(config);
      for (int envs : {1, 3}) {
        const BatchState s = make_batch_state(model, envs);
        const BatchActions a = make_batch_actions(model, envs);
        EXPECT_EQ(batch_state_bytes(model, envs), allocated_bytes(s, a))
            << envs << " environments, max_received_messages " << max_received << ", motion "
            << static_cast<int>(motion);
      }
    }
  }
}

TEST(MemoryBudget, ABatchTooLargeIsRefusedNamingTheFieldsAndTheMemory) {
  Config config = testing::paper_config();
  config.uav.count = 1000;
  config.targets.count = 1000000;
  config.base_stations.assign(10000, Vec3{});
  const Model model = make_model(config);
  // bs_target_gain and the SNR scratch alone: 2 x 10^4 x 10^6 doubles = 149 GiB.
  EXPECT_GT(batch_state_bytes(model, 1), 1.6e11);
  // On a machine with more memory than that, a data-segment limit of 100 GiB stands in.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_DATA, &old), 0);
  rlimit lowered = old;
  if (lowered.rlim_cur == RLIM_INFINITY || lowered.rlim_cur > (rlim_t{100} << 30)) lowered.rlim_cur = rlim_t{100} << 30;
  ASSERT_EQ(setrlimit(RLIMIT_DATA, &lowered), 0);
  ASSERT_GT(batch_state_bytes(model, 1), memory_limit().bytes);
  try {
    (void)make_batch_state(model, 1);
    setrlimit(RLIMIT_DATA, &old);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    setrlimit(RLIMIT_DATA, &old);
    const std::string what = e.what();
    EXPECT_NE(what.find("uav.count = 1000"), std::string::npos) << what;
    EXPECT_NE(what.find("base_stations = 10000"), std::string::npos) << what;
    EXPECT_NE(what.find("targets.count = 1000000"), std::string::npos) << what;
    EXPECT_NE(what.find("need 149."), std::string::npos) << what;
    EXPECT_NE(what.find("GiB for 1 environment"), std::string::npos) << what;
  }
}

TEST(MemoryBudget, TheLimitIsNoMoreThanPhysicalMemoryAndFollowsUlimit) {
  const MemoryLimit before = memory_limit();
  EXPECT_GT(before.bytes, 0);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_DATA, &old), 0);
  rlimit lowered = old;
  // A soft limit of half the current budget becomes the budget.
  lowered.rlim_cur = static_cast<rlim_t>(before.bytes / 2);
  if (old.rlim_max != RLIM_INFINITY && lowered.rlim_cur > old.rlim_max) lowered.rlim_cur = old.rlim_max;
  ASSERT_EQ(setrlimit(RLIMIT_DATA, &lowered), 0);
  const MemoryLimit after = memory_limit();
  ASSERT_EQ(setrlimit(RLIMIT_DATA, &old), 0);
  EXPECT_EQ(after.bytes, static_cast<double>(lowered.rlim_cur));
  EXPECT_EQ(after.source, "RLIMIT_DATA (ulimit -d)");
}

TEST(MemoryBudget, FormatsBinaryUnits) {
  EXPECT_EQ(format_bytes(880), "880 B");
  EXPECT_EQ(format_bytes(1536), "1.5 KiB");
  EXPECT_EQ(format_bytes(23.4 * 1024 * 1024 * 1024), "23.4 GiB");
}

}  // namespace
}  // namespace isac::sim
