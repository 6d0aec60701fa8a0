// The twin's input checks: every malformed action or message is rejected with a reason,
// stale ones are told apart, and good ones pass.
#include "services/twin/validate.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "services/sim/config.hpp"
#include "services/twin/twin.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

class ValidateTest : public ::testing::Test {
 protected:
  ValidateTest() : model(sim::make_model(sim::load_config(testing::paper_config_path()))) {}

  isac::msg::Action action(int uav, int move, int power) const {
    isac::msg::Action a;
    a.uav_id(uav);
    a.run_id(key.run_id);
    a.episode(key.episode);
    a.step(key.step);
    a.move(move);
    a.power_index(power);
    return a;
  }
  isac::msg::Message message(int sender, std::vector<float> values) const {
    isac::msg::Message m;
    m.sender(sender);
    m.run_id(key.run_id);
    m.episode(key.episode);
    m.step(key.step);
    m.values(std::move(values));
    return m;
  }
  std::vector<float> zeros() const { return std::vector<float>(model.message_size, 0.0f); }

  sim::Model model;
  StepKey key{42, 3, 17};
};

TEST_F(ValidateTest, AcceptsWellFormedActionsForTheOpenStep) {
  EXPECT_EQ(check_action(model, action(0, 0, 0), key, true).verdict, Verdict::kAccepted);
  EXPECT_EQ(check_action(model, action(model.num_uavs - 1, sim::kHoverMove, sim::kSilentPower), key, true).verdict,
            Verdict::kAccepted);
  EXPECT_EQ(check_action(model, action(2, 7, model.num_powers - 1), key, true).verdict, Verdict::kAccepted);
}

TEST_F(ValidateTest, RejectsUnknownUavsAndOutOfRangeIndices) {
  for (const auto& a : {action(-1, 0, 0), action(model.num_uavs, 0, 0), action(99, 0, 0), action(0, -1, 0),
                        action(0, sim::kHoverMove + 1, 0), action(0, 0, -2), action(0, 0, model.num_powers)}) {
    const Check c = check_action(model, a, key, true);
    EXPECT_EQ(c.verdict, Verdict::kRejected)
        << "uav " << a.uav_id() << " move " << a.move() << " power " << a.power_index();
    EXPECT_FALSE(c.reason.empty());
  }
  EXPECT_NE(check_action(model, action(99, 0, 0), key, true).reason.find("uav_id = 99: expected 0.."),
            std::string::npos);
}

TEST_F(ValidateTest, MalformedIsRejectedEvenWhenStale) {
  auto a = action(0, 12, 0);
  a.run_id(7);
  EXPECT_EQ(check_action(model, a, key, true).verdict, Verdict::kRejected);
}

TEST_F(ValidateTest, ActionsForAnotherRunEpisodeOrStepAreStale) {
  auto a = action(0, 0, 0);
  a.run_id(7);
  EXPECT_EQ(check_action(model, a, key, true).verdict, Verdict::kStale);
  a = action(0, 0, 0);
  a.step(key.step - 1);
  EXPECT_EQ(check_action(model, a, key, true).verdict, Verdict::kStale);
  a = action(0, 0, 0);
  a.episode(key.episode + 1);
  EXPECT_EQ(check_action(model, a, key, true).verdict, Verdict::kStale);
  EXPECT_EQ(check_action(model, action(0, 0, 0), key, false).verdict, Verdict::kStale);
}

TEST_F(ValidateTest, MessagesNeedTheRightLengthAndFiniteValues) {
  EXPECT_EQ(check_message(model, message(1, zeros()), key, true).verdict, Verdict::kAccepted);
  auto nan = zeros();
  nan[3] = std::numeric_limits<float>::quiet_NaN();
  auto inf = zeros();
  inf[0] = -std::numeric_limits<float>::infinity();
  for (const auto& m : {message(1, nan), message(1, inf), message(1, std::vector<float>(model.message_size + 1)),
                        message(1, {}), message(-1, zeros()), message(model.num_uavs, zeros())}) {
    const Check c = check_message(model, m, key, true);
    EXPECT_EQ(c.verdict, Verdict::kRejected) << "sender " << m.sender() << ", " << m.values().size() << " values";
    EXPECT_FALSE(c.reason.empty());
  }
  auto old = message(1, zeros());
  old.step(key.step + 5);
  EXPECT_EQ(check_message(model, old, key, true).verdict, Verdict::kStale);
}

TEST(TwinOptionsTest, ZeroDeadlineIsNamed) {
  const sim::Model model = sim::make_model(sim::load_config(testing::paper_config_path()));
  TwinOptions o;
  o.deadline_ms = 0;
  try {
    Twin twin(model, o);
    FAIL() << "a 0 ms deadline was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("deadline_ms = 0: expected at least 1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace isac::twin
