#include "core/config.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smarl::core {
namespace {

using ::testing::HasSubstr;

struct InnerConfig {
  double lr = 3e-4;
  std::vector<int> sizes = {32, 64};
  template <class V>
  void visit(V& v) {
    v("lr", lr, Range<double>{0.0, 1.0});
    v("sizes", sizes, Range<int>{1, 4096});
  }
};

struct OuterConfig {
  int num_envs = 16;
  bool use_rnn = true;
  std::string mode = "fast";
  int64_t seed = 7;
  InnerConfig params;
  template <class V>
  void visit(V& v) {
    v("num_envs", num_envs, Range<int>{1, 1024});
    v("use_rnn", use_rnn);
    v("mode", mode, OneOf{{"fast", "slow"}});
    v("seed", seed);
    v("params", params);
  }
};

ConfigError parse_error(const Json& j) {
  try {
    parse_config<OuterConfig>(j, "algo");
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError for " << j.dump();
  return ConfigError("", "");
}

TEST(Config, DefaultsComeFromTheStruct) {
  const auto config = parse_config<OuterConfig>(Json::object(), "algo");
  EXPECT_EQ(config.num_envs, 16);
  EXPECT_TRUE(config.use_rnn);
  EXPECT_DOUBLE_EQ(config.params.lr, 3e-4);
  EXPECT_EQ(config.params.sizes, (std::vector<int>{32, 64}));
}

TEST(Config, JsonOverridesNestedFields) {
  const auto config = parse_config<OuterConfig>(
      Json::parse(R"({"num_envs": 4, "params": {"lr": 0.01, "sizes": [8]}, "mode": "slow"})"),
      "algo");
  EXPECT_EQ(config.num_envs, 4);
  EXPECT_DOUBLE_EQ(config.params.lr, 0.01);
  EXPECT_EQ(config.params.sizes, (std::vector<int>{8}));
  EXPECT_EQ(config.mode, "slow");
  EXPECT_EQ(config.seed, 7);
}

TEST(Config, UnknownKeyNamesPathAndAllowedKeys) {
  const auto e = parse_error(Json::parse(R"({"params": {"lr_actr": 0.1}})"));
  EXPECT_EQ(e.path(), "algo.params.lr_actr");
  EXPECT_THAT(e.what(), HasSubstr("unknown key; allowed: lr, sizes"));
}

TEST(Config, RangeAndTypeErrors) {
  EXPECT_EQ(parse_error(Json::parse(R"({"num_envs": 0})")).path(), "algo.num_envs");
  EXPECT_THAT(parse_error(Json::parse(R"({"num_envs": 0})")).what(),
              HasSubstr("0 is out of range [1, 1024]"));
  EXPECT_THAT(parse_error(Json::parse(R"({"num_envs": 2.5})")).what(),
              HasSubstr("expected an integer, got 2.5"));
  EXPECT_THAT(parse_error(Json::parse(R"({"use_rnn": 1})")).what(),
              HasSubstr("expected true or false"));
  EXPECT_THAT(parse_error(Json::parse(R"({"mode": "medium"})")).what(),
              HasSubstr("\"medium\" is not one of: fast, slow"));
  EXPECT_EQ(parse_error(Json::parse(R"({"params": {"sizes": [8, 0]}})")).path(),
            "algo.params.sizes[1]");
  EXPECT_THAT(parse_error(Json::parse(R"({"num_envs": 1e12})")).what(),
              HasSubstr("does not fit"));
  EXPECT_THAT(parse_error(Json::parse(R"({"params": 3})")).what(), HasSubstr("expected an object"));
}

TEST(Config, IntegralFloatIsAcceptedForIntegers) {
  EXPECT_EQ(parse_config<OuterConfig>(Json::parse(R"({"num_envs": 8.0})"), "").num_envs, 8);
}

TEST(Config, WriterRoundTripsEveryField) {
  OuterConfig config;
  config.num_envs = 3;
  config.params.sizes = {1, 2, 3};
  const Json written = config_to_json(config);
  EXPECT_EQ(written.dump(),
            R"({"mode":"fast","num_envs":3,"params":{"lr":0.0003,"sizes":[1,2,3]},"seed":7,"use_rnn":true})");
  const auto back = parse_config<OuterConfig>(written, "");
  EXPECT_EQ(config_to_json(back), written);
}

TEST(Config, OverrideSetsNestedValuesAndParsesJson) {
  Json doc = Json::parse(R"({"train": {"iterations": 10}})");
  apply_override(doc, "train.iterations=25");
  apply_override(doc, "algo.params.lr=0.5");
  apply_override(doc, "env.id=LidarSpread");
  apply_override(doc, "algo.sizes=[1,2]");
  EXPECT_EQ(doc["train"]["iterations"], 25);
  EXPECT_DOUBLE_EQ(doc["algo"]["params"]["lr"].get<double>(), 0.5);
  EXPECT_EQ(doc["env"]["id"], "LidarSpread");
  EXPECT_EQ(doc["algo"]["sizes"], Json::parse("[1,2]"));
  EXPECT_THROW(apply_override(doc, "no_equals_sign"), ConfigError);
  EXPECT_THROW(apply_override(doc, "train.iterations.x=1"), ConfigError);
  EXPECT_THROW(apply_override(doc, "a..b=1"), ConfigError);
}

// Found by tools/fuzz.sh (tests/data/fuzz/experiment_reader/regression_override_not_utf8.txt): a
// --set value that is not UTF-8 became a JSON string that could not be written or even named in
// an error message (nlohmann's type_error escaped as an internal error).
TEST(Config, OverrideThatIsNotUtf8IsAConfigError) {
  Json doc = {{"env", {{"num_agents", 3}}}};
  EXPECT_THAT([&] { apply_override(doc, "env.num_agents=-4s\x91\x01"); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("--set: not valid UTF-8")));
  EXPECT_THAT([&] { apply_override(doc, "na\xffme=x"); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("not valid UTF-8")));
  EXPECT_EQ(doc["env"]["num_agents"], 3);
  // A string value that is not UTF-8 inside a document is named without throwing.
  EXPECT_EQ(describe_json(Json(std::string("a\xff"))), "\"a\xEF\xBF\xBD\"");
}

TEST(Config, DeepMergeMergesObjectsAndReplacesTheRest) {
  Json base = Json::parse(R"({"a": {"x": 1, "y": [1, 2]}, "b": 2})");
  deep_merge(base, Json::parse(R"({"a": {"y": [3], "z": 4}, "c": 5})"));
  EXPECT_EQ(base, Json::parse(R"({"a": {"x": 1, "y": [3], "z": 4}, "b": 2, "c": 5})"));
}

class ConfigFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("smarl_config_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "base");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }
  std::filesystem::path dir_;
};

TEST_F(ConfigFiles, ExtendsChainMergesBaseFirst) {
  write("base/root.json", R"({"train": {"iterations": 5, "seed": 1}, "env": {"id": "A"}})");
  write("base/mid.json", R"({"extends": "root.json", "train": {"seed": 2}})");
  const auto file = write("top.json", R"({"extends": "base/mid.json", "train": {"iterations": 9}})");
  const Json doc = read_json_with_extends(file);
  EXPECT_EQ(doc, Json::parse(R"({"env": {"id": "A"}, "train": {"iterations": 9, "seed": 2}})"));
}

TEST_F(ConfigFiles, ExtendsCycleAndMissingBaseAreErrors) {
  write("a.json", R"({"extends": "b.json"})");
  const auto b = write("b.json", R"({"extends": "a.json"})");
  EXPECT_THAT([&] { read_json_with_extends(b); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("cycle")));
  const auto c = write("c.json", R"({"extends": "missing.json"})");
  EXPECT_THAT([&] { read_json_with_extends(c); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("no such file")));
  // A folder is no file: "" and "base" name folders (a fuzz finding: reading a folder threw
  // std::ios_base::failure, not a one-line error).
  for (const char* folder : {R"({"extends": ""})", R"({"extends": "base"})"}) {
    const auto d = write("d.json", folder);
    EXPECT_THAT([&] { read_json_with_extends(d); },
                ::testing::ThrowsMessage<ConfigError>(HasSubstr("no such file")))
        << folder;
  }
  EXPECT_THAT([&] { read_json_file((dir_ / "base").string()); },
              ::testing::ThrowsMessage<IoError>(HasSubstr("is a folder")));
}

TEST_F(ConfigFiles, ExtendsWithTheSmarlPrefixReadsTheShippedExperiments) {
  // A file outside smarl's folder extends the shipped recipe (this build tree: the source tree's
  // experiments/); its own keys win.
  const auto file = write("mine.json", R"({"extends": "smarl:base/recipe.json",
                                           "train": {"iterations": 3}})");
  const Json doc = read_json_with_extends(file);
  EXPECT_EQ(doc["train"]["iterations"], 3);
  EXPECT_EQ(doc["train"]["num_envs"], 32);  // base/recipe.json's
  EXPECT_EQ(doc["recipe"]["epoch_ppo"], 4);
  EXPECT_FALSE(doc.contains("extends"));
  const auto missing = write("missing.json", R"({"extends": "smarl:base/nothing.json"})");
  EXPECT_THAT([&] { read_json_with_extends(missing); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("experiments/base/nothing.json")));
}

TEST_F(ConfigFiles, ParseErrorNamesFileAndLine) {
  const auto file = write("bad.json", "{\n  \"a\": 1,\n  \"b\": \n}\n");
  try {
    read_json_file(file);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_THAT(e.what(), HasSubstr("line 4"));
  }
  EXPECT_THROW(read_json_file((dir_ / "nothere.json").string()), IoError);
  // Found by tools/fuzz.sh (regression_number_overflow.txt): a number beyond a double's range is
  // nlohmann's out_of_range, not a parse_error, and escaped as an internal error.
  const auto huge = write("huge.json", "{\"a\": 1e99999}");
  EXPECT_THAT([&] { read_json_file(huge); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("number overflow")));
}

}  // namespace
}  // namespace smarl::core
