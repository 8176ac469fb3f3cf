#include "mapfuse/core/registry.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/plugin.hpp"
#include "mapfuse/test/support.hpp"
#include "plugin/example_interface.hpp"

namespace mapfuse {
namespace {

namespace fs = std::filesystem;
using test::Greeter;

struct PoliteParams {
  std::string title = "Dr.";
  template <class V>
  void visit(V& v) {
    v.param("title", title, "", "Title put before the name.");
  }
  std::string validate() const { return ""; }
};

class PoliteGreeter final : public Greeter {
 public:
  using Params = PoliteParams;
  explicit PoliteGreeter(Params p) : p_(std::move(p)) {}

 protected:
  std::string doGreet(const std::string& who) const override {
    return "Hello " + p_.title + " " + who;
  }

 private:
  Params p_;
};

TEST(Registry, CreatesRegisteredTypesWithParams) {
  PluginRegistry reg;
  reg.of<Greeter>().add<PoliteGreeter>("polite", "Greets politely.");
  const Config cfg = Config::fromString("g: {type: polite, params: {title: Prof.}}\n", "p.yaml");
  auto g = reg.of<Greeter>().create(cfg, parseStageSpec(cfg, cfg.root()["g"], "greeter"));
  EXPECT_EQ(g->greet("Ada"), "Hello Prof. Ada");
  EXPECT_EQ(reg.of<Greeter>().create("polite")->greet("Bo"), "Hello Dr. Bo");
}

TEST(Registry, UnknownTypeListsValidOnesWithPosition) {
  PluginRegistry reg;
  reg.of<Greeter>().add<PoliteGreeter>("polite", "Greets politely.");
  const Config cfg = Config::fromString("g:\n  type: polit\n", "p.yaml");
  try {
    reg.of<Greeter>().create(cfg, parseStageSpec(cfg, cfg.root()["g"], "greeter"));
    FAIL();
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("p.yaml:2:9"), std::string::npos) << msg;
    EXPECT_NE(msg.find("unknown greeter type 'polit'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("did you mean 'polite'"), std::string::npos) << msg;
  }
}

TEST(Registry, DuplicateNamesAreRejected) {
  PluginRegistry reg;
  reg.of<Greeter>().add<PoliteGreeter>("polite", "x");
  EXPECT_THROW(reg.of<Greeter>().add<PoliteGreeter>("polite", "x"), ConfigError);
}

TEST(Registry, DescribeAllCarriesParams) {
  PluginRegistry reg;
  reg.of<Greeter>().add<PoliteGreeter>("polite", "Greets politely.");
  const auto all = reg.describeAll();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].interface_name, "greeter");
  EXPECT_EQ(all[0].params.at(0).name, "title");
  EXPECT_EQ(all[0].params.at(0).default_value, "Dr.");
}

TEST(Registry, LoadsAnOutOfTreePluginNamedInYaml) {
  PluginRegistry reg;
  const Config cfg = Config::fromString(
      "plugins: [" + test::testPath("test_plugin") + "]\ng: {type: loud, params: {repeat: 3}}\n",
      "p.yaml");
  for (const auto& p : cfg.root()["plugins"]) reg.loadLibrary(p.as<std::string>());
  auto g = reg.of<Greeter>().create(cfg, parseStageSpec(cfg, cfg.root()["g"], "greeter"));
  EXPECT_EQ(g->greet("ada"), "HELLO ADA!!!");
  EXPECT_EQ(reg.loadedLibraries().size(), 1u);
  // The plugin's params are validated like built-ins'.
  const Config bad = Config::fromString("g: {type: loud, params: {repeat: 0}}\n", "p.yaml");
  EXPECT_THROW(reg.of<Greeter>().create(bad, parseStageSpec(bad, bad.root()["g"], "greeter")),
               ConfigError);
}

TEST(Registry, LoadingTheSameLibraryAgainRegistersNothingTwice) {
  // A pipeline is parsed more than once in one process (robots, then the server's fusion).
  PluginRegistry reg;
  const std::string path = test::testPath("test_plugin");
  reg.loadLibrary(path);
  EXPECT_NO_THROW(reg.loadLibrary(path));
  // The same file through another spelling of its path is the same library.
  const fs::path p(path);
  EXPECT_NO_THROW(reg.loadLibrary((p.parent_path() / "." / p.filename()).string()));
  EXPECT_EQ(reg.loadedLibraries().size(), 1u);
  EXPECT_EQ(reg.of<Greeter>().types(), std::vector<std::string>{"loud"});
}

TEST(Registry, MissingOrInvalidPluginLibrariesAreClearErrors) {
  PluginRegistry reg;
  EXPECT_THROW(reg.loadLibrary("/nonexistent/libnothing.so"), ConfigError);
  test::TempDir dir;
  const std::string fake = (dir / "libfake.so").string();
  { std::ofstream(fake) << "not an ELF file"; }
  EXPECT_THROW(reg.loadLibrary(fake), ConfigError);
  // A real library that exports no entry point (libm has none of ours).
  try {
    reg.loadLibrary("/lib/x86_64-linux-gnu/libm.so.6");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("exports no mapfuse_register_plugins"), std::string::npos);
  }
}

}  // namespace
}  // namespace mapfuse
