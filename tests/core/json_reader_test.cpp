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

// read_naming_file: every error of a read names the file, once.
TEST(ReadNamingFile, EveryErrorNamesTheFileOnce) {
  using funphase::InputError;
  using funphase::read_naming_file;
  // What InputError's text is for (file, 0, problem), to compare whole messages.
  auto as_input = [](const std::string& problem) { return std::string(InputError("a.json", 0, problem).what()); };
  EXPECT_EQ(read_naming_file("a.json", "bad run config", [] { return 7; }), 7);
  // The strict reader's error gets the file.
  EXPECT_EQ(error_message([] {
              read_naming_file("a.json", "bad run config", [] {
                int64_t steps = 0;
                JsonObjectReader(json::parse(R"({"steps": 2.5})"), "train").optional("steps", steps);
              });
            }),
            as_input("train.steps: expected an integer, got 2.5"));
  // A JSON library error gets the file and what was being read.
  std::string library;
  try {
    (void)json::parse("{}").at("model");
  } catch (const json::exception& e) {
    library = e.what();
  }
  ASSERT_FALSE(library.empty());
  EXPECT_EQ(error_message([] {
              read_naming_file("a.json", "bad run config", [] { return json::parse("{}").at("model").get<int>(); });
            }),
            as_input("bad run config: " + library));
  // An error that names its own file keeps it (no second file name).
  EXPECT_EQ(error_message([] {
              read_naming_file("a.json", "bad run config", [] { throw InputError("b.bvh", 3, "no ROOT"); });
            }),
            std::string(InputError("b.bvh", 3, "no ROOT").what()));
}
