#include "services/sim/json_reader.hpp"

#include <cstdio>
#include <filesystem>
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

// Writes `text` to a fresh file under the test temp directory and returns its path.
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/json_reader_" + name;
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return path;
}

std::string file_error_of(const std::string& path) {
  return error_of([&] { read_json_file(path); });
}

TEST(ReadJsonFile, ReadsOneDocument) {
  const auto path = write_temp("good.json", "{\"a\": [1, 2.5], \"b\": {\"c\": \"x\"}}\n\n");
  const json j = read_json_file(path);
  EXPECT_EQ(j["a"][1].get<double>(), 2.5);
  EXPECT_EQ(j["b"]["c"], "x");
}

TEST(ReadJsonFile, SecondDocumentIsRejectedWithFileLineAndColumn) {
  const auto path = write_temp("two.json", "{\"a\": 1}\n{\"b\": 2}\n");
  const auto e = file_error_of(path);
  EXPECT_NE(e.find(path + ": unexpected content after the JSON document at line 2, column 1"), std::string::npos) << e;
}

TEST(ReadJsonFile, TrailingGarbageIsRejectedWithLineAndColumn) {
  const auto path = write_temp("garbage.json", "{\"a\": 1}  xyz");
  const auto e = file_error_of(path);
  EXPECT_NE(e.find(path + ": unexpected content after the JSON document at line 1, column 11"), std::string::npos) << e;
}

TEST(ReadJsonFile, MalformedDocumentNamesFileLineAndColumn) {
  const auto path = write_temp("cut.json", "{\n  \"a\": ");
  const auto e = file_error_of(path);
  EXPECT_NE(e.find(path + ": malformed JSON at line 2, column"), std::string::npos) << e;
  EXPECT_EQ(e.find("[json.exception"), std::string::npos) << e;
}

TEST(ReadJsonFile, DuplicateKeyIsRejectedNamingKeyAndFile) {
  const auto root = write_temp("dup_root.json", "{\"a\": 1, \"b\": 2, \"a\": 3}");
  const auto e = file_error_of(root);
  EXPECT_NE(e.find(root + ": duplicate key \"a\" in the document root"), std::string::npos) << e;
  const auto nested = write_temp("dup_nested.json", "{\"s\": [{\"x\": 1}, {\"x\": 1, \"x\": 2}]}");
  const auto e2 = file_error_of(nested);
  EXPECT_NE(e2.find(nested + ": duplicate key \"x\" in s[1]"), std::string::npos) << e2;
  // The same key in sibling objects is no duplicate.
  EXPECT_NO_THROW(read_json_file(write_temp("siblings.json", "{\"p\": {\"x\": 1}, \"q\": {\"x\": 1}}")));
}

TEST(ReadJsonFile, NumberTooLargeForADoubleNamesFileAndField) {
  const auto path = write_temp("huge.json", "{\"comm\": {\"list\": [1, 2, 1e999]}}");
  const auto e = file_error_of(path);
  EXPECT_NE(e.find(path + ": comm.list[2]: number 1e999 is too large for a double"), std::string::npos) << e;
  EXPECT_EQ(e.find("json.exception"), std::string::npos) << e;
}

TEST(ReadJsonFile, DirectoryIsNamedAsADirectory) {
  const std::string dir = ::testing::TempDir() + "/json_reader_dir";
  std::filesystem::create_directories(dir);
  const auto e = file_error_of(dir);
  EXPECT_NE(e.find(dir + ": is a directory, expected a JSON file"), std::string::npos) << e;
}

TEST(ReadJsonFile, MissingFileIsNamed) {
  const auto e = file_error_of("/nonexistent/x.json");
  EXPECT_NE(e.find("/nonexistent/x.json: cannot open file"), std::string::npos) << e;
}

TEST(ReadJsonFile, TextSourceIsNamed) {
  const auto e = error_of([] { parse_json_text("[1] [2]", "stdin"); });
  EXPECT_NE(e.find("stdin: unexpected content after the JSON document at line 1, column 5"), std::string::npos) << e;
}

}  // namespace
}  // namespace isac::sim
