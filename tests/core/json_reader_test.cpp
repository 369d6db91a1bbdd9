// The strict JSON object reader: required/optional keys, unknown keys,
// and no silent conversions (a fraction is no integer, a number no boolean).
#include "funphase/core/json_reader.h"

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

using funphase::Error;
using funphase::JsonObjectReader;
using nlohmann::json;

using funphase::testing::error_message;

TEST(JsonObjectReader, ReadsRequiredAndOptionalKeysAndKeepsDefaults) {
  const json j = json::parse(R"({"steps": 10, "lr": 0.5, "name": "a", "on": true, "big": 2.0, "list": [1, 2]})");
  int64_t steps = 0, big = 0;
  double lr = 0, absent = 7.0;
  std::string name;
  bool on = false;
  std::vector<int> list;
  JsonObjectReader r(j, "train");
  r.required("steps", steps);
  r.optional("lr", lr);
  r.optional("name", name);
  r.optional("on", on);
  r.optional("big", big);
  r.optional("list", list);
  r.optional("absent", absent);
  EXPECT_NO_THROW(r.finish());
  EXPECT_EQ(steps, 10);
  EXPECT_EQ(big, 2);  // a whole number written as 2.0 is an integer
  EXPECT_DOUBLE_EQ(lr, 0.5);
  EXPECT_EQ(name, "a");
  EXPECT_TRUE(on);
  EXPECT_EQ(list, (std::vector<int>{1, 2}));
  EXPECT_DOUBLE_EQ(absent, 7.0);
}

TEST(JsonObjectReader, RefusesWhatWouldBeSilentlyConverted) {
  auto read_int = [](const char* text) {
    return error_message([&] {
      int64_t v = 0;
      JsonObjectReader(json::parse(text), "model").required("channels", v);
    });
  };
  EXPECT_EQ(read_int(R"({"channels": 2.5})"), "model.channels: expected an integer, got 2.5");
  EXPECT_EQ(read_int(R"({"channels": "32"})"), "model.channels: expected an integer, got \"32\"");
  EXPECT_EQ(read_int(R"({})"), "model.channels: missing key");
  EXPECT_EQ(read_int(R"([1])"), "model: expected a JSON object, got array");
  EXPECT_NE(error_message([] {
              bool b = false;
              JsonObjectReader(json::parse(R"({"flag": 1})"), "m").optional("flag", b);
            }).find("expected true or false"),
            std::string::npos);
  EXPECT_NE(error_message([] {
              uint64_t seed = 0;
              JsonObjectReader(json::parse(R"({"seed": -1})"), "m").optional("seed", seed);
            }).find("expected a non-negative integer"),
            std::string::npos);
  EXPECT_NE(error_message([] {
              double x = 0;
              JsonObjectReader(json::parse(R"({"x": null})"), "m").optional("x", x);
            }).find("expected a number"),
            std::string::npos);
}

TEST(JsonObjectReader, FinishNamesTheFirstUnknownKey) {
  const json j = json::parse(R"({"steps": 1, "stpes": 2})");
  int64_t steps = 0;
  JsonObjectReader r(j, "train");
  r.optional("steps", steps);
  EXPECT_EQ(error_message([&] { r.finish(" (a typo?)"); }), "train.stpes: unknown key (a typo?)");
}
