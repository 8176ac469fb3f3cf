// One command-line convention (docs/cli.md): global options after the sub-command, --help with
// defaults and without test-only flags, --json [FILE], old spellings that warn, exit codes.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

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

}  // namespace
}  // namespace mapfuse::test
