// One command-line convention (docs/cli.md): global options after the sub-command, --help with
// defaults and without test-only flags, --json [FILE], old spellings that warn, exit codes.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

/// The sub-commands `mapfuse <path> --help` lists under "Subcommands:".
std::vector<std::string> subcommandsOf(const std::string& path) {
  const auto help = runMapfuse(path + " --help");
  std::istringstream in(help.output);
  std::vector<std::string> names;
  bool listing = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Subcommands:", 0) == 0 || line.rfind("SUBCOMMANDS:", 0) == 0) {
      listing = true;
      continue;
    }
    if (!listing) continue;
    if (line.empty() || line[0] != ' ') break;
    std::istringstream words(line);
    std::string name;
    if (words >> name) names.push_back(name);
  }
  return names;
}

/// Every command path ("run", "bench gicp", "eval map", ...), walking the help pages.
std::vector<std::string> allCommands() {
  std::vector<std::string> out, todo = subcommandsOf("");
  while (!todo.empty()) {
    const std::string path = todo.back();
    todo.pop_back();
    out.push_back(path);
    for (const auto& sub : subcommandsOf(path)) todo.push_back(path + " " + sub);
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// One option of a help page: its names ("-o,--out"), the type shown ("DIR", "[FILE]",
/// "INT=0", "" for a flag) and its description (joined over wrapped lines).
struct HelpOption {
  std::vector<std::string> names;
  std::string type, text;
  bool has(const std::string& name) const {
    return std::find(names.begin(), names.end(), name) != names.end();
  }
};

std::vector<HelpOption> optionsOf(const std::string& help) {
  std::vector<HelpOption> out;
  std::istringstream in(help);
  for (std::string line; std::getline(in, line);) {
    const auto start = line.find_first_not_of(' ');
    if (start == std::string::npos || start == 0) continue;
    if (line[start] != '-') {
      if (!out.empty() && start > 2) out.back().text += " " + line.substr(start);
      continue;
    }
    std::istringstream words(line.substr(start));
    HelpOption o;
    std::string names;
    words >> names;
    std::istringstream split(names);
    for (std::string n; std::getline(split, n, ',');) o.names.push_back(n);
    // The type follows the names: one word in capitals (TEXT, INT:POSITIVE=0, DIR=out) or
    // [FILE]; a flag has none.
    std::string word;
    if (words >> word) {
      const std::string head = word.substr(0, word.find_first_of(":="));
      const bool type =
          head == "[FILE]" || (!head.empty() && std::all_of(head.begin(), head.end(), [](char c) {
            return std::isupper(static_cast<unsigned char>(c)) != 0;
          }));
      if (type) o.type = word;
      std::getline(words, o.text);
      if (!type) o.text = word + o.text;
    }
    out.push_back(o);
  }
  return out;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

TEST(CliConventions, LogLevelIsAcceptedAfterTheSubcommand) {
  const auto before = runMapfuse("--log-level debug describe voxel");
  const auto after = runMapfuse("describe voxel --log-level debug");
  EXPECT_EQ(before.exit_code, 0) << before.output;
  EXPECT_EQ(after.exit_code, 0) << after.output;
  EXPECT_EQ(before.output, after.output);
  EXPECT_EQ(runMapfuse("describe voxel --log-level loud").exit_code, 5);
}

TEST(CliConventions, HelpShowsDefaultsAndHidesFaultInjection) {
  const auto render = runMapfuse("render --help");
  EXPECT_NE(render.output.find("--width INT=1280"), std::string::npos) << render.output;
  const auto serve = runMapfuse("serve --help");
  ASSERT_EQ(serve.exit_code, 0) << serve.output;
  EXPECT_NE(serve.output.find("--store"), std::string::npos) << serve.output;
  EXPECT_EQ(serve.output.find("crash-after"), std::string::npos) << serve.output;
}

TEST(CliConventions, JsonWithoutFileGoesToStdoutWithFileBesideTheTable) {
  TempDir dir;
  std::ofstream(dir / "t.txt") << "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n3 2 0 0 0 0 0 1\n"
                                  "4 2 1 0 0 0 0 1\n";
  const std::string t = (dir / "t.txt").string();
  const auto bare = runMapfuse("eval ate --gt " + t + " --est " + t + " --json");
  ASSERT_EQ(bare.exit_code, 0) << bare.output;
  EXPECT_EQ(nlohmann::json::parse(bare.output)["matched"], 4);
  const auto file =
      runMapfuse("eval ate --gt " + t + " --est " + t + " --json " + (dir / "a.json").string());
  ASSERT_EQ(file.exit_code, 0) << file.output;
  EXPECT_NE(file.output.find("rmse"), std::string::npos) << "the table on stdout";
  std::ifstream in(dir / "a.json");
  EXPECT_EQ(nlohmann::json::parse(in)["matched"], 4);
}

TEST(CliConventions, OldSpellingsWarnAndStillWork) {
  TempDir dir;
  const auto r = runMapfuse("simulate " + (dir / "none.yaml").string() + " --out " +
                            (dir / "o").string() + " --first-frame 2");
  EXPECT_NE(r.output.find("--first-frame is deprecated; use --first"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("none.yaml"), std::string::npos) << "parsed on to the scene file";
}

TEST(CliConventions, UnknownOptionsAndCommandsAreABadConfiguration) {
  EXPECT_EQ(runMapfuse("describe --no-such-option").exit_code, 5);
  EXPECT_EQ(runMapfuse("no-such-command").exit_code, 5);
  EXPECT_EQ(runMapfuse("--help").exit_code, 0);
  EXPECT_EQ(runMapfuse("--version").exit_code, 0);
}

TEST(CliConventions, EveryCommandsHelpFollowsTheOptionRules) {
  const std::vector<std::string> commands = allCommands();
  // The walk itself: the commands of every build, and both levels below them.
  for (const char* expected : {"run", "optimize", "bench", "bench pgo", "eval", "eval ate"})
    EXPECT_NE(std::find(commands.begin(), commands.end(), expected), commands.end()) << expected;
  std::size_t benches = 0;
  for (const auto& command : commands) {
    const auto help = runMapfuse(command + " --help");
    ASSERT_EQ(help.exit_code, 0) << command << ": " << help.output;
    const auto options = optionsOf(help.output);
    std::map<std::string, const HelpOption*> by_name;
    for (const auto& o : options)
      for (const auto& n : o.names) by_name[n] = &o;
    for (const auto& o : options) {
      const std::string what = command + " " + o.names.back() + " " + o.type + ": " + o.text;
      if (o.has("--out")) {
        EXPECT_EQ(o.type.rfind("DIR", 0), 0u) << "an --out is a folder: " << what;
        EXPECT_NE(lower(o.text).find("folder"), std::string::npos) << what;
      }
      if (o.has("--output")) {
        EXPECT_EQ(o.type.rfind("FILE", 0), 0u) << "an --output is one file: " << what;
        EXPECT_EQ(lower(o.text).find("folder"), std::string::npos) << what;
      }
      if (o.has("--json")) {
        EXPECT_EQ(o.type, "[FILE]") << "--json [FILE] everywhere: " << what;
      }
      for (const auto& n : o.names) {
        EXPECT_FALSE(n == "--last" || (n.size() > 5 && n.substr(n.size() - 5) == "-last"))
            << "frame ranges are --first/--frames: " << what;
        EXPECT_NE(n, "--first-frame") << what;
        if (n.size() >= 7 && n.substr(n.size() - 5) == "first") {
          EXPECT_TRUE(by_name.count(n.substr(0, n.size() - 5) + "frames"))
              << n << " without its --frames: " << command;
        }
      }
    }
    if (command.rfind("bench ", 0) == 0) {
      ++benches;
      EXPECT_TRUE(by_name.count("--json")) << command << " has no --json [FILE]";
    }
  }
  EXPECT_GE(benches, 4u) << "the walk found the benches";
}

TEST(CliConventions, BenchJsonWithoutFileGoesToStdoutWithFileBesideTheTable) {
  TempDir dir;
  // Two poses, one odometry edge (identity information): the smallest graph to optimise.
  std::ofstream(dir / "g.g2o") << "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
                                  "VERTEX_SE3:QUAT 1 1.1 0 0 0 0 0 1\n"
                                  "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 "
                                  "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n";
  const std::string bench = "bench pgo " + (dir / "g.g2o").string() + " --init odometry --no-pcl";
  const auto bare = runMapfuse(bench + " --json");
  ASSERT_EQ(bare.exit_code, 0) << bare.output;
  const auto rows = nlohmann::json::parse(bare.output);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["dataset"], "g");
  EXPECT_TRUE(rows[0]["usable"].get<bool>());
  const auto file = runMapfuse(bench + " --json " + (dir / "b.json").string());
  ASSERT_EQ(file.exit_code, 0) << file.output;
  EXPECT_NE(file.output.find("optimizer"), std::string::npos) << "the table on stdout";
  EXPECT_FALSE(nlohmann::json::accept(file.output)) << "not JSON: " << file.output;
  std::ifstream in(dir / "b.json");
  EXPECT_EQ(nlohmann::json::parse(in)[0]["optimizer"], "ceres");
}

TEST(CliConventions, TheOldLastIsAFrameRangeThatWarns) {
  TempDir dir;
  const std::string tsdf = "bench tsdf --sequence " + (dir / "none").string();
  const auto old = runMapfuse(tsdf + " --first 5 --last 9");
  EXPECT_NE(old.output.find("--last is deprecated; use --frames"), std::string::npos) << old.output;
  EXPECT_NE(old.output.find("none"), std::string::npos) << "parsed on to the sequence";
  const auto before = runMapfuse(tsdf + " --first 5 --last 3");
  EXPECT_EQ(before.exit_code, 5) << before.output;
  EXPECT_NE(before.output.find("--last 3 is before --first 5"), std::string::npos) << before.output;
  const auto both = runMapfuse(tsdf + " --frames 2 --last 3");
  EXPECT_EQ(both.exit_code, 5) << both.output;
  EXPECT_NE(both.output.find("--frames or --last, not both"), std::string::npos) << both.output;
  const auto gicp =
      runMapfuse("bench gicp --sequence " + dir.path().string() + " --first 2 --last 1");
  EXPECT_EQ(gicp.exit_code, 5) << gicp.output;
  const auto out = runMapfuse("eval detection --pipeline none.yaml --sequence none --out x.json");
  EXPECT_NE(out.output.find("--out is deprecated; use --json FILE"), std::string::npos)
      << out.output;
}

// `eval detection --annotated DIR --json` without FILE: stdout is the JSON alone (the per-detector
// table lines went to stdout before it, so the output did not parse).
TEST(CliConventions, EvalDetectionOnPhotosWithBareJsonPrintsOnlyTheJson) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  fs::copy_file(kitchen / "frame-000000.color.jpg", dir / "a.jpg");
  std::ofstream(dir / "a.txt") << "0 0.5 0.5 0.2 0.2\n";  // YOLO: class cx cy w h
  const auto pipeline = sourceDir() / "pipelines" / "sim_rendezvous.yaml";
  const std::string eval =
      "eval detection --pipeline " + pipeline.string() + " --annotated " + dir.path().string();
  const auto bare = runMapfuse(eval + " --json");
  ASSERT_EQ(bare.exit_code, 0) << bare.output;
  ASSERT_TRUE(nlohmann::json::accept(bare.output)) << bare.output;
  EXPECT_EQ(nlohmann::json::parse(bare.output)["images"], 1);
  const auto table = runMapfuse(eval);
  ASSERT_EQ(table.exit_code, 0) << table.output;
  EXPECT_NE(table.output.find("precision"), std::string::npos) << table.output;
}

}  // namespace
}  // namespace mapfuse::test
