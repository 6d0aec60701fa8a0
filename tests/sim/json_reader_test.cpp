#include "services/sim/json_reader.hpp"

#include <functional>

#include <gtest/gtest.h>

namespace isac::sim {
namespace {

using nlohmann::json;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonReader, ReadsNumbersInRange) {
  json j = {{"a", 3.5}, {"b", 7}};
  JsonReader r(j, "root");
  EXPECT_DOUBLE_EQ(r.number("a", 0, 10), 3.5);
  EXPECT_EQ(r.integer("b", 0, 10), 7);
  EXPECT_NO_THROW(r.finish());
}

TEST(JsonReader, OutOfRangeNamesKeyAndRange) {
  json j = {{"speed_mps", -3}};
  JsonReader r(j, "uav");
  const auto e = error_of([&] { r.number("speed_mps", 0, 1000); });
  EXPECT_NE(e.find("uav.speed_mps"), std::string::npos) << e;
  EXPECT_NE(e.find("[0, 1000]"), std::string::npos) << e;
}

TEST(JsonReader, WrongTypeAndMissingKeyAreErrors) {
  json j = {{"a", "text"}};
  JsonReader r(j, "");
  EXPECT_NE(error_of([&] { r.number("a", 0, 1); }).find("expected a number"), std::string::npos);
  EXPECT_NE(error_of([&] { r.number("missing", 0, 1); }).find("missing: missing required key"), std::string::npos);
}

TEST(JsonReader, UnknownKeyIsRejectedByFinish) {
  json j = {{"a", 1}, {"typo", 2}};
  JsonReader r(j, "sec");
  r.number("a", 0, 5);
  EXPECT_NE(error_of([&] { r.finish(); }).find("sec.typo: unknown key"), std::string::npos);
}

TEST(JsonReader, IntegerRejectsFractions) {
  json j = {{"n", 2.5}};
  JsonReader r(j, "");
  EXPECT_NE(error_of([&] { r.integer("n", 0, 5); }).find("expected an integer"), std::string::npos);
}

TEST(JsonReader, TextMustBeOneOfAllowed) {
  json j = {{"mode", "fast"}};
  JsonReader r(j, "reward");
  const auto e = error_of([&] { r.text("mode", {"db_sum", "linear_snr"}); });
  EXPECT_NE(e.find("reward.mode"), std::string::npos) << e;
  EXPECT_NE(e.find("db_sum, linear_snr"), std::string::npos) << e;
}

TEST(JsonReader, ArrayLengthAndElementsChecked) {
  json j = {{"v", {1, 2, 300}}};
  JsonReader r(j, "");
  EXPECT_NE(error_of([&] { r.numbers("v", 0, 100, 1, 5); }).find("v[2] = 300"), std::string::npos);
  JsonReader r2(j, "");
  EXPECT_NE(error_of([&] { r2.numbers("v", 0, 1000, 1, 2); }).find("expected 1 to 2 entries"), std::string::npos);
}

}  // namespace
}  // namespace isac::sim
