#include "mapfuse/core/config.hpp"

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse {
namespace {

std::optional<std::string> fakeEnv(const std::string& name) {
  if (name == "HOME_DIR") return std::string("/home/robot");
  if (name == "EMPTY") return std::string("");
  return std::nullopt;
}

TEST(ExpandVariables, SetUnsetAndDefault) {
  EXPECT_EQ(expandVariables("${HOME_DIR}/data", fakeEnv), "/home/robot/data");
  EXPECT_EQ(expandVariables("${MISSING:-../shared/data}/x", fakeEnv), "../shared/data/x");
  EXPECT_EQ(expandVariables("${HOME_DIR:-nope}", fakeEnv), "/home/robot");
  EXPECT_EQ(expandVariables("${EMPTY:-fallback}", fakeEnv), "fallback");
  EXPECT_EQ(expandVariables("a${HOME_DIR}b${HOME_DIR}c", fakeEnv), "a/home/robotb/home/robotc");
  EXPECT_EQ(expandVariables("no variables", fakeEnv), "no variables");
}

TEST(ExpandVariables, UnsetWithoutDefaultNamesTheVariable) {
  try {
    expandVariables("${NOT_THERE}/x", fakeEnv);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("NOT_THERE"), std::string::npos);
  }
  EXPECT_THROW(expandVariables("${unterminated", fakeEnv), ConfigError);
}

TEST(Config, ExpandsEnvironmentInScalarsAndReportsPositions) {
  setenv("MAPFUSE_TEST_VAR", "kitchen", 1);
  const Config cfg = Config::fromString("a:\n  b: ${MAPFUSE_TEST_VAR}\n  c: [1, 2]\n", "p.yaml");
  EXPECT_EQ(cfg.root()["a"]["b"].as<std::string>(), "kitchen");
  EXPECT_EQ(cfg.where(cfg.root()["a"]["b"]), "p.yaml:2:6");
}

TEST(Config, UnsetVariableErrorHasFileLineColumn) {
  try {
    Config::fromString("x: 1\ny: ${MAPFUSE_SURELY_UNSET_VAR}\n", "p.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("p.yaml:2:4"), std::string::npos) << e.what();
  }
}

TEST(Config, SyntaxErrorHasPosition) {
  try {
    Config::fromString("a: [1, 2\nb: 3\n", "bad.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:"), std::string::npos) << e.what();
  }
}

TEST(Config, OverridesSetNestedKeysAndListItems) {
  const Config cfg =
      Config::fromString("robots:\n  - grabber: {type: tum, params: {last: 10}}\n", "p.yaml",
                         {"robots.0.grabber.params.last=99", "mapper.type=voxel",
                          "robots.0.grabber.type=seven_scenes"});
  EXPECT_EQ(cfg.root()["robots"][0]["grabber"]["params"]["last"].as<int>(), 99);
  EXPECT_EQ(cfg.root()["robots"][0]["grabber"]["type"].as<std::string>(), "seven_scenes");
  EXPECT_EQ(cfg.root()["mapper"]["type"].as<std::string>(), "voxel");
  EXPECT_EQ(cfg.where(cfg.root()["robots"][0]["grabber"]["params"]["last"]), "p.yaml (--set)");
}

TEST(Config, BadOverridesAreClear) {
  EXPECT_THROW(Config::fromString("a: 1\n", "p", {"novalue"}), ConfigError);
  EXPECT_THROW(Config::fromString("a: [1]\n", "p", {"a.5=2"}), ConfigError);
  EXPECT_THROW(Config::fromString("a: 1\n", "p", {"a.b=2"}), ConfigError);
}

TEST(Config, MissingFileIsIoError) {
  EXPECT_THROW(Config::load("/nonexistent/pipeline.yaml"), IoError);
}

TEST(Config, CheckKeysSuggestsTheClosestName) {
  const Config cfg = Config::fromString("mapper: {}\nrobts: []\n", "p.yaml");
  try {
    checkKeys(cfg, cfg.root(), {"mapper", "robots", "outputs"}, "the pipeline");
    FAIL();
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("p.yaml:2:1"), std::string::npos) << msg;
    EXPECT_NE(msg.find("did you mean 'robots'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("mapper, robots, outputs"), std::string::npos) << msg;
  }
}

TEST(Config, StageSpecNeedsTypeAndOnlyTypeAndParams) {
  const Config cfg = Config::fromString(
      "good: {type: voxel, params: {leaf_size_m: 0.02}}\nnotype: {params: {}}\n"
      "extra: {type: voxel, parms: {}}\nscalar: voxel\n",
      "p.yaml");
  const StageSpec s = parseStageSpec(cfg, cfg.root()["good"], "mapper");
  EXPECT_EQ(s.type, "voxel");
  EXPECT_DOUBLE_EQ(s.params["leaf_size_m"].as<double>(), 0.02);
  EXPECT_THROW(parseStageSpec(cfg, cfg.root()["notype"], "mapper"), ConfigError);
  EXPECT_THROW(parseStageSpec(cfg, cfg.root()["extra"], "mapper"), ConfigError);
  EXPECT_THROW(parseStageSpec(cfg, cfg.root()["scalar"], "mapper"), ConfigError);
}

}  // namespace
}  // namespace mapfuse

namespace mapfuse {
namespace {

TEST(Config, StageSpecsCanBeAssignedEvenWithoutParams) {
  // Regression: yaml-cpp's Node::operator= assigns into the referenced node and threw
  // "invalid node" when a stage without params was assigned to another StageSpec.
  const Config cfg = Config::fromString("a: {type: x}\nb: {type: y, params: {k: 1}}\n", "p.yaml");
  StageSpec s;
  s = parseStageSpec(cfg, cfg.root()["a"], "a");
  EXPECT_EQ(s.type, "x");
  EXPECT_FALSE(s.params.IsDefined() && !s.params.IsNull());
  StageSpec t = parseStageSpec(cfg, cfg.root()["b"], "b");
  s = t;
  EXPECT_EQ(s.params["k"].as<int>(), 1);
  // Assignment rebinds: the config's own nodes are untouched.
  EXPECT_EQ(cfg.root()["a"]["type"].as<std::string>(), "x");
}

}  // namespace
}  // namespace mapfuse
