#include "mapfuse/core/params.hpp"

#include <gtest/gtest.h>

namespace mapfuse {
namespace {

enum class Norm { kL1, kL2, kHamming };

struct DemoParams {
  double leaf_size_m = 0.01;
  int max_iterations = 30;
  bool enabled = true;
  std::string name = "demo";
  Norm norm = Norm::kL2;
  std::vector<double> offset_m{0.0, 0.0, 0.0};

  template <class V>
  void visit(V& v) {
    v.param("leaf_size_m", leaf_size_m, "m", "Edge length of a voxel.");
    v.param("max_iterations", max_iterations, "", "Iteration limit.");
    v.param("enabled", enabled, "", "Switch.");
    v.param("name", name, "", "A name.");
    v.choice("norm", norm,
             EnumTable<Norm>{{"l1", Norm::kL1}, {"l2", Norm::kL2}, {"hamming", Norm::kHamming}},
             "Descriptor distance.");
    v.param("offset_m", offset_m, "m", "Offset.");
  }
  std::string validate() const {
    if (leaf_size_m <= 0)
      return "leaf_size_m must be > 0 (got " + std::to_string(leaf_size_m) + ")";
    if (offset_m.size() != 3) return "offset_m needs 3 numbers";
    return "";
  }
};

DemoParams parse(const std::string& yaml) {
  const Config cfg = Config::fromString(yaml, "p.yaml");
  return parseParams<DemoParams>(cfg, cfg.root()["params"], "mapper 'demo'");
}

std::string errorOf(const std::string& yaml) {
  try {
    parse(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

struct GateDemo {
  int min_inliers = 12;
  double max_rmse_m = 0.02;
  template <class V>
  void visit(V& v) {
    v.param("min_inliers", min_inliers, "", "Inliers at least.");
    v.param("max_rmse_m", max_rmse_m, "m", "RMSE at most.");
  }
  std::string validate() const { return min_inliers >= 0 ? "" : "min_inliers must be >= 0"; }
};
struct NestedDemo {
  double radius_m = 1.0;
  GateDemo gate;
  template <class V>
  void visit(V& v) {
    v.param("radius_m", radius_m, "m", "Radius.");
    v.section("gate", gate, "Acceptance");
    v.deprecated("gate_min_inliers", gate.min_inliers, "gate.min_inliers");
  }
  std::string validate() const { return ""; }
};

NestedDemo parseNested(const std::string& yaml) {
  const Config cfg = Config::fromString(yaml, "p.yaml");
  return parseParams<NestedDemo>(cfg, cfg.root()["params"], "graph 'demo'");
}

TEST(Params, SectionsAreNestedMapsReadStrictlyAndValidated) {
  const NestedDemo p = parseNested("params: {radius_m: 2, gate: {min_inliers: 30}}\n");
  EXPECT_EQ(p.gate.min_inliers, 30);
  EXPECT_DOUBLE_EQ(p.gate.max_rmse_m, 0.02);
  EXPECT_EQ(parseNested("params: {gate: }\n").gate.min_inliers, 12);
  try {
    parseNested("params:\n  gate: {min_inlier: 3}\n");
    FAIL();
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("p.yaml:2:"), std::string::npos) << m;
    EXPECT_NE(m.find("unknown parameter 'min_inlier'"), std::string::npos) << m;
    EXPECT_NE(m.find("did you mean 'min_inliers'"), std::string::npos) << m;
  }
  try {
    parseNested("params: {gate: {min_inliers: -1}}\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("min_inliers must be >= 0"), std::string::npos);
  }
  EXPECT_THROW(parseNested("params: {gate: 3}\n"), ConfigError);
}

TEST(Params, DeprecatedKeysAreReadButOnlyTheNewNamesDescribedAndWritten) {
  EXPECT_EQ(parseNested("params: {gate_min_inliers: 40}\n").gate.min_inliers, 40);
  const auto infos = describeParams<NestedDemo>();
  std::vector<std::string> names;
  for (const auto& i : infos) names.push_back(i.name);
  EXPECT_EQ(names, (std::vector<std::string>{"radius_m", "gate.min_inliers", "gate.max_rmse_m"}));
  EXPECT_EQ(infos[1].doc, "Acceptance: Inliers at least.");
  const YAML::Node y = paramsToYaml(NestedDemo{});
  EXPECT_EQ(y["gate"]["min_inliers"].as<int>(), 12);
  EXPECT_FALSE(y["gate_min_inliers"]);
}

TEST(Params, DefaultsWhenAbsent) {
  const DemoParams p = parse("other: 1\n");
  EXPECT_DOUBLE_EQ(p.leaf_size_m, 0.01);
  EXPECT_EQ(p.norm, Norm::kL2);
}

TEST(Params, ReadsEveryKind) {
  const DemoParams p = parse(
      "params:\n  leaf_size_m: 0.05\n  max_iterations: 7\n  enabled: false\n  name: x\n"
      "  norm: hamming\n  offset_m: [1, 2, 3]\n");
  EXPECT_DOUBLE_EQ(p.leaf_size_m, 0.05);
  EXPECT_EQ(p.max_iterations, 7);
  EXPECT_FALSE(p.enabled);
  EXPECT_EQ(p.name, "x");
  EXPECT_EQ(p.norm, Norm::kHamming);
  EXPECT_EQ(p.offset_m, (std::vector<double>{1, 2, 3}));
}

TEST(Params, UnknownKeyHasLineColumnSuggestionAndValidNames) {
  const std::string msg = errorOf("params:\n  leaf_size: 0.05\n");
  EXPECT_NE(msg.find("p.yaml:2:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown parameter 'leaf_size'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'leaf_size_m'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("max_iterations"), std::string::npos) << msg;
}

TEST(Params, WrongTypeNamesKeyAndExpectedType) {
  const std::string msg = errorOf("params:\n  max_iterations: lots\n");
  EXPECT_NE(msg.find("p.yaml:2:19"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expects int"), std::string::npos) << msg;
  EXPECT_NE(errorOf("params:\n  max_iterations: 1.5\n"), "");
  EXPECT_NE(errorOf("params:\n  offset_m: 3\n"), "");
  EXPECT_NE(errorOf("params: [1, 2]\n"), "");
}

TEST(Params, EnumByNameOnlyWithValidChoices) {
  const std::string msg = errorOf("params:\n  norm: 2\n");
  EXPECT_NE(msg.find("valid values: l1, l2, hamming"), std::string::npos) << msg;
}

TEST(Params, ValidateRunsAfterParsing) {
  const std::string msg = errorOf("params:\n  leaf_size_m: -1\n");
  EXPECT_NE(msg.find("leaf_size_m must be > 0"), std::string::npos) << msg;
}

TEST(Params, DescribeListsDefaultsUnitsAndChoices) {
  const auto infos = describeParams<DemoParams>();
  ASSERT_EQ(infos.size(), 6u);
  EXPECT_EQ(infos[0].name, "leaf_size_m");
  EXPECT_EQ(infos[0].unit, "m");
  EXPECT_EQ(infos[0].default_value, "0.01");
  EXPECT_EQ(infos[0].type, "double");
  EXPECT_EQ(infos[4].type, "enum");
  EXPECT_EQ(infos[4].default_value, "l2");
  EXPECT_EQ(infos[4].choices.size(), 3u);
  EXPECT_EQ(infos[5].default_value, "[0, 0, 0]");
}

TEST(Params, WriterRoundTrips) {
  DemoParams p;
  p.norm = Norm::kL1;
  p.max_iterations = 3;
  const YAML::Node node = paramsToYaml(p);
  const Config cfg = Config::fromString(YAML::Dump(node), "round");
  const DemoParams q = parseParams<DemoParams>(cfg, cfg.root(), "demo");
  EXPECT_EQ(q.norm, Norm::kL1);
  EXPECT_EQ(q.max_iterations, 3);
}

}  // namespace
}  // namespace mapfuse
