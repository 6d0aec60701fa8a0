// The memory budget: the buffer tables (batch_buffers.hpp) cover BatchState and BatchActions,
// batch_state_bytes equals what make_batch_state and make_batch_actions allocate, the scratch
// follows its layouts, and a batch that cannot fit is refused naming the fields and the memory
// needed.
#include "services/sim/memory_budget.hpp"

#include <algorithm>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>
#include <sys/resource.h>

#include "services/sim/batch_buffers.hpp"
#include "services/sim/sensing.hpp"
#include "services/sim/world.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

// Bytes the table's vectors of a batch hold: capacity (what was allocated) times element size.
double allocated_bytes(const Model& model, const BatchState& s, const BatchActions& a) {
  double bytes = 0;
  const auto add = [&bytes](const char*, const auto& buffer, size_t, const auto&) {
    bytes += static_cast<double>(buffer.capacity() * sizeof(typename std::decay_t<decltype(buffer)>::value_type));
  };
  for_each_batch_buffer(model, s, add);
  for_each_action_buffer(model, a, add);
  return bytes;
}

// Byte offsets of the vectors a table visits inside `object`, sorted.
template <typename Object, typename ForEach>
std::vector<size_t> visited_offsets(const Object& object, ForEach for_each) {
  std::vector<size_t> offsets;
  for_each([&](const char*, const auto& buffer, size_t, const auto&) {
    offsets.push_back(
        static_cast<size_t>(reinterpret_cast<const char*>(&buffer) - reinterpret_cast<const char*>(&object)));
  });
  std::sort(offsets.begin(), offsets.end());
  return offsets;
}

// The offsets are consecutive vectors from `first` to the end of an object of `size` bytes:
// no vector member of the struct is missing from its table, none is listed twice.
void expect_vectors_fill(const std::vector<size_t>& offsets, size_t first, size_t size) {
  constexpr size_t kVectorBytes = sizeof(std::vector<int>);
  ASSERT_FALSE(offsets.empty());
  for (size_t i = 0; i < offsets.size(); ++i) EXPECT_EQ(offsets[i], first + i * kVectorBytes) << "entry " << i;
  EXPECT_EQ(first + offsets.size() * kVectorBytes, size);
}

TEST(MemoryBudget, TheTablesListEveryVectorOfTheStructs) {
  const Model model = make_model(testing::paper_config());
  const BatchState s;
  const BatchActions a;
  // BatchState: num_envs, then vectors only; BatchActions: vectors only.
  expect_vectors_fill(visited_offsets(s, [&](auto visit) { for_each_batch_buffer(model, s, visit); }),
                      alignof(std::vector<int>), sizeof(BatchState));
  expect_vectors_fill(visited_offsets(a, [&](auto visit) { for_each_action_buffer(model, a, visit); }), 0,
                      sizeof(BatchActions));
}

// Models for the budget's checks: all M - 1 messages per receiver (the step's noise in one
// fill), the 2 strongest (ranking scratch), M - 1 given explicitly, and a swarm whose noise
// exceeds one fill (drawn message by message); static
// targets and moving ones (their leg state and generators).
std::vector<Model> budget_models() {
  Config config = testing::paper_config();
  config.uav.q_max = 3;
  config.targets.count = 41;
  config.comm.message_size = 5;
  std::vector<Model> models;
  for (const TargetMotion motion : {TargetMotion::kStatic, TargetMotion::kRandomWaypoint}) {
    config.targets.motion = motion;
    config.uav.count = 7;
    for (int max_received : {0, 2, 6}) {
      config.comm.max_received_messages = max_received;
      models.push_back(make_model(config));
    }
    config.uav.count = 120;  // 120 x 119 x 5 = 71,400 noise values > kMessageNoiseBatch
    config.comm.max_received_messages = 0;
    models.push_back(make_model(config));
  }
  return models;
}

TEST(MemoryBudget, CountsEveryArrayOfTheBatch) {
  for (const Model& model : budget_models()) {
    for (int envs : {1, 3}) {
      const BatchState s = make_batch_state(model, envs);
      const BatchActions a = make_batch_actions(model, envs);
      EXPECT_EQ(batch_state_bytes(model, envs), allocated_bytes(model, s, a))
          << envs << " environments, M " << model.num_uavs << ", slots " << model.num_message_slots << ", motion "
          << model.targets_move;
    }
  }
}

TEST(MemoryBudget, ScratchFollowsTheModel) {
  for (const Model& model : budget_models()) {
    const size_t N = 3, M = model.num_uavs, K = model.num_bs, q = model.num_targets;
    const BatchState s = make_batch_state(model, static_cast<int>(N));
    const bool all_slots = model.num_message_slots == model.num_uavs - 1;
    SCOPED_TRACE("M " + std::to_string(M) + ", slots " + std::to_string(model.num_message_slots));
    EXPECT_EQ(s.scratch_snr.size(), N * (K * q + 5 * q));
    EXPECT_EQ(s.scratch_senders.size(), all_slots ? 0 : N * M);
    EXPECT_EQ(s.scratch_obs_targets.size(), N * model.q_max);
    EXPECT_EQ(s.scratch_listed_targets.size(), N * q);
    EXPECT_EQ(s.target_rng.size(), model.targets_move ? N * q : 0);
  }
}

TEST(MemoryBudget, SensingScratchPartsFollowEachOther) {
  const SensingScratchLayout layout = sensing_scratch_layout(4, 100);
  EXPECT_EQ(layout.gain_by_target, 0u);
  EXPECT_EQ(layout.best_bs_target, 400u);
  EXPECT_EQ(layout.inv_d2, 500u);
  EXPECT_EQ(layout.target_x, 600u);
  EXPECT_EQ(layout.target_y, 700u);
  EXPECT_EQ(layout.target_z, 800u);
  EXPECT_EQ(layout.doubles, 900u);
  EXPECT_EQ(sensing_scratch_doubles(4, 100), 900u);
}

TEST(MemoryBudget, ListedTargetsScratchIsClearBetweenSteps) {
  Config config = testing::paper_config();
  config.uav.q_max = 10;
  const Model model = make_model(config);
  BatchState s = make_batch_state(model, 2);
  BatchActions a = make_batch_actions(model, 2);
  reset_all(model, s, 7);
  int sensed = 0;
  for (int t = 0; t < 20; ++t) {
    for (size_t i = 0; i < a.move.size(); ++i) a.move[i] = static_cast<int>((i + t) % kNumMoves);
    step(model, s, a);
    for (int n : s.sensed_count) sensed += n;
    EXPECT_EQ(std::count(s.scratch_listed_targets.begin(), s.scratch_listed_targets.end(), 0),
              static_cast<long>(s.scratch_listed_targets.size()))
        << "step " << t;
  }
  EXPECT_GT(sensed, 0);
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
