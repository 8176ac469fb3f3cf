#include "mapfuse/io/g2o.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

void writeText(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

/// Expects an IoError whose message contains every fragment.
template <class F>
void expectIoError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "expected IoError";
  } catch (const IoError& e) {
    for (const auto& frag : fragments)
      EXPECT_NE(std::string(e.what()).find(frag), std::string::npos)
          << "'" << e.what() << "' lacks '" << frag << "'";
  }
}

struct Counts {
  const char* file;
  std::size_t vertices;
  std::size_t edges;
};

class G2oBenchmarkFiles : public ::testing::TestWithParam<Counts> {};

TEST_P(G2oBenchmarkFiles, ReadsAllVerticesAndEdges) {
  MAPFUSE_REQUIRE_DATA(dir, "g2o");
  const auto c = GetParam();
  const PoseGraph g = readG2o((dir / c.file).string());
  EXPECT_EQ(g.nodeCount(), c.vertices);
  EXPECT_EQ(g.edgeCount(), c.edges);
  EXPECT_EQ(g.robots(), std::vector<int>{1});
  EXPECT_TRUE(g.hasNode({1, 0}));
  EXPECT_TRUE(g.hasNode({1, static_cast<std::int64_t>(c.vertices) - 1}));
}

INSTANTIATE_TEST_SUITE_P(SeSync, G2oBenchmarkFiles,
                         ::testing::Values(Counts{"sphere2500.g2o", 2500, 4949},
                                           Counts{"parking-garage.g2o", 1661, 6275},
                                           Counts{"smallGrid3D.g2o", 125, 297},
                                           Counts{"tinyGrid3D.g2o", 9, 11}));

TEST(G2o, ParsesValuesOfFirstLines) {
  MAPFUSE_REQUIRE_DATA(dir, "g2o");
  const PoseGraph g = readG2o((dir / "sphere2500.g2o").string());
  // VERTEX_SE3:QUAT 1 0.341895 -0.0416997 0.0330394 -0.00189341 0.00395691 0.0899835 0.995934
  const auto& n1 = g.node({1, 1});
  EXPECT_NEAR(n1.T_world_node.translation().x(), 0.341895, 1e-12);
  EXPECT_NEAR(n1.T_world_node.translation().y(), -0.0416997, 1e-12);
  const Eigen::Quaterniond q(n1.T_world_node.rotation());
  EXPECT_NEAR(std::abs(q.z()), 0.0899835, 1e-5);
  EXPECT_EQ(g.edges().front().kind, EdgeKind::kOdometry);
  EXPECT_TRUE(g.edges().front().information.isApprox(g.edges().front().information.transpose()));
}

TEST(G2o, WriteReadRoundTripKeepsPosesAndInformation) {
  MAPFUSE_REQUIRE_DATA(dir, "g2o");
  const PoseGraph g = readG2o((dir / "smallGrid3D.g2o").string());
  test::TempDir tmp;
  const auto out = (tmp / "round.g2o").string();
  writeG2o(g, out);
  const PoseGraph h = readG2o(out);
  ASSERT_EQ(h.nodeCount(), g.nodeCount());
  ASSERT_EQ(h.edgeCount(), g.edgeCount());
  for (const auto& [id, n] : g.nodes())
    EXPECT_TRUE(h.node(id).T_world_node.isApprox(n.T_world_node, 1e-12)) << id.str();
  for (std::size_t i = 0; i < g.edgeCount(); ++i) {
    EXPECT_EQ(h.edges()[i].from, g.edges()[i].from);
    EXPECT_TRUE(h.edges()[i].T_from_to.isApprox(g.edges()[i].T_from_to, 1e-12));
    EXPECT_EQ(h.edges()[i].information, g.edges()[i].information);
  }
  EXPECT_NEAR(h.chi2(), g.chi2(), 1e-9 * (1 + g.chi2()));
  // Only the final file is left in the folder.
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 1);
}

TEST(G2o, PlainIdsTakeTheCallersRobot) {
  test::TempDir tmp;
  writeText(tmp / "g.g2o",
            "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 5 1 0 0 0 0 0 1\n"
            "EDGE_SE3:QUAT 0 5 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n"
            "FIX 0\n");
  G2oReadOptions o;
  o.robot = 3;
  const PoseGraph g = readG2o((tmp / "g.g2o").string(), o);
  EXPECT_TRUE(g.hasNode({3, 5}));
  EXPECT_TRUE(g.node({3, 0}).fixed);
  EXPECT_FALSE(g.node({3, 5}).fixed);
  EXPECT_EQ(g.edges()[0].kind, EdgeKind::kLoopClosure);
  EXPECT_NEAR(g.chi2(), 0.0, 1e-12);
  // FIX survives the round trip.
  writeG2o(g, (tmp / "h.g2o").string());
  EXPECT_TRUE(readG2o((tmp / "h.g2o").string(), o).node({3, 0}).fixed);
}

TEST(G2o, SymbolKeysMapLettersToRobots) {
  EXPECT_EQ(symbolKey({1, 0}), 6989586621679009792ULL);                  // 'a' << 56
  EXPECT_EQ(nodeFromSymbolKey(7061644215716937730ULL), (NodeId{2, 2}));  // 'b', 2
  EXPECT_EQ(nodeFromSymbolKey(symbolKey({26, 123456789})), (NodeId{26, 123456789}));
  EXPECT_THROW(symbolKey({27, 0}), InputError);
  EXPECT_THROW(nodeFromSymbolKey(42), InputError);
}

TEST(G2o, MultiRobotFilesMergeWithoutDuplicateEdges) {
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/2robots");
  const auto r = readG2oDetailed({(dir / "0.g2o").string(), (dir / "1.g2o").string()});
  EXPECT_EQ(r.ids, G2oIds::kSymbol);
  EXPECT_EQ(r.graph.robots(), (std::vector<int>{1, 2}));
  EXPECT_EQ(r.graph.nodeCount(), 64u);
  // 80 + 80 edges, of which 16 inter-robot edges are in both files; fullGraph.g2o has 144.
  EXPECT_EQ(r.duplicate_edges, 16u);
  EXPECT_EQ(r.graph.edgeCount(), 144u);
  std::size_t links = 0;
  for (const auto& e : r.graph.edges()) links += e.kind == EdgeKind::kLink;
  EXPECT_EQ(links, 16u);
  const PoseGraph full = readG2o((dir / "fullGraph.g2o").string());
  EXPECT_EQ(full.edgeCount(), 144u);
  EXPECT_NEAR(r.graph.chi2(), full.chi2(), 1e-6 * (1 + full.chi2()));
}

TEST(G2o, FourRobotsAndPerRobotRewriteReproducesKeys) {
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/4robots");
  std::vector<std::string> files;
  for (int i = 0; i < 4; ++i) files.push_back((dir / (std::to_string(i) + ".g2o")).string());
  const PoseGraph g = readG2oFiles(files);
  EXPECT_EQ(g.robots(), (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(g.edgeCount(), readG2o((dir / "fullGraph.g2o").string()).edgeCount());

  test::TempDir tmp;
  std::vector<std::string> rewritten;
  for (int robot = 1; robot <= 4; ++robot) {
    G2oWriteOptions w;
    w.ids = G2oIds::kSymbol;
    w.robot = robot;
    rewritten.push_back((tmp / (std::to_string(robot) + ".g2o")).string());
    writeG2o(g, rewritten.back(), w);
  }
  // Same vertex keys as the original file of robot 'a'.
  auto keys = [](const std::string& path) {
    std::ifstream in(path);
    std::vector<std::string> out;
    for (std::string tag, id, rest; in >> tag >> id && std::getline(in, rest);)
      if (tag == "VERTEX_SE3:QUAT") out.push_back(id);
    return out;
  };
  auto a = keys(files[0]), b = keys(rewritten[0]);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  const PoseGraph again = readG2oFiles(rewritten);
  EXPECT_EQ(again.nodeCount(), g.nodeCount());
  EXPECT_EQ(again.edgeCount(), g.edgeCount());
}

TEST(G2o, SingleRobotFileOfASetNeedsDropDanglingEdges) {
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/2robots");
  const auto path = (dir / "0.g2o").string();
  expectIoError([&] { readG2o(path); }, {path + ":", "refers to a vertex"});
  G2oReadOptions o;
  o.drop_dangling_edges = true;
  const auto r = readG2oDetailed({path}, o);
  EXPECT_EQ(r.graph.nodeCount(), 32u);
  EXPECT_EQ(r.dangling_edges.size(), 16u);
  EXPECT_EQ(r.graph.edgeCount(), 64u);
}

TEST(G2o, PlainIdsRefuseSeveralRobotsOnWrite) {
  PoseGraph g;
  g.addNode({{1, 0}, Eigen::Isometry3d::Identity(), 0.0, false});
  g.addNode({{2, 0}, Eigen::Isometry3d::Identity(), 0.0, false});
  test::TempDir tmp;
  G2oWriteOptions w;
  w.ids = G2oIds::kPlain;
  EXPECT_THROW(writeG2o(g, (tmp / "x.g2o").string(), w), InputError);
  EXPECT_FALSE(fs::exists(tmp / "x.g2o"));
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

TEST(G2o, BadInputsNameFileAndLine) {
  test::TempDir tmp;
  const std::string good = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n";
  struct Case {
    std::string text;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {good + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0", "has 12 values, expected 30"},
      {good + "VERTEX_SE3:QUAT 2 1 0 zero 0 0 0 1\n", "z is 'zero'"},
      {good + "VERTEX_SE3:QUAT 3 1 0 0 0 0 0 0\n", "quaternion"},
      {good + "VERTEX_SE3:QUAT -4 1 0 0 0 0 0 1\n", "vertex id is '-4'"},
      {good + "VERTEX_SE2 5 1 0 0\n", "unsupported g2o record 'VERTEX_SE2'"},
      {good + "VERTEX_SE3:QUAT 6 1 0 nan 0 0 0 1\n", "finite"},
      {good + "FIX 9\n", "FIX names vertex 9"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto path = (tmp / ("bad" + std::to_string(i) + ".g2o")).string();
    writeText(path, cases[i].text);
    expectIoError([&] { readG2o(path); }, {path + ":3:", cases[i].fragment});
  }
  expectIoError([&] { readG2o((tmp / "missing.g2o").string()); }, {"missing.g2o"});
}

}  // namespace
}  // namespace mapfuse::io
