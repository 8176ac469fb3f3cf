#include "mapfuse/web/access.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/test/support.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

TEST(Access, ConstantTimeEqual) {
  EXPECT_TRUE(constantTimeEqual("abc", "abc"));
  EXPECT_TRUE(constantTimeEqual("", ""));
  EXPECT_FALSE(constantTimeEqual("abc", "abd"));
  EXPECT_FALSE(constantTimeEqual("abc", "ab"));
  EXPECT_FALSE(constantTimeEqual("ab", "abc"));
  EXPECT_FALSE(constantTimeEqual("", "a"));
  // A prefix of the right token is not the token.
  EXPECT_FALSE(constantTimeEqual(std::string("abc\0", 4), "abc"));
}

TEST(Access, RandomTokensDiffer) {
  const std::string a = randomToken(), b = randomToken();
  EXPECT_EQ(a.size(), 32u);
  EXPECT_NE(a, b);
}

TEST(Access, LoopbackHosts) {
  EXPECT_TRUE(isLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(isLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(isLoopbackHost("::1"));
  EXPECT_TRUE(isLoopbackHost("localhost"));
  EXPECT_FALSE(isLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(isLoopbackHost("192.168.1.2"));
  EXPECT_FALSE(isLoopbackHost("127.0.0.1.evil.example"));
  EXPECT_FALSE(isLoopbackHost(""));
}

class ResolveInside : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir.path() / "root" / "sub");
    fs::create_directories(dir.path() / "root2");
    std::ofstream(dir.path() / "root" / "sub" / "ok.js") << "ok";
    std::ofstream(dir.path() / "secret.txt") << "secret";
    std::ofstream(dir.path() / "root2" / "x.js") << "x";
    fs::create_symlink(dir.path() / "secret.txt", dir.path() / "root" / "out.txt");
    fs::create_symlink(dir.path(), dir.path() / "root" / "updir");
    fs::create_symlink("sub/ok.js", dir.path() / "root" / "in.js");
  }
  std::string root() const { return (dir.path() / "root").string(); }
  test::TempDir dir;
};

TEST_F(ResolveInside, FilesInsideResolve) {
  EXPECT_EQ(resolveInside(root(), "sub/ok.js"),
            fs::canonical(dir.path() / "root" / "sub" / "ok.js").string());
  // A symlink that stays inside is fine.
  EXPECT_EQ(resolveInside(root(), "in.js"), resolveInside(root(), "sub/ok.js"));
}

TEST_F(ResolveInside, EscapesAreRefused) {
  for (const std::string& p : std::vector<std::string>{
           "../secret.txt", "sub/../../secret.txt", "sub/../ok.js", "./sub/ok.js", "/etc/passwd",
           dir.path().string() + "/secret.txt", "out.txt", "updir/secret.txt", "sub//ok.js", "",
           "sub", "missing.js", "sub\\..\\..\\secret.txt", std::string("sub/ok.js\0", 10),
           "../root2/x.js"})
    EXPECT_THROW(resolveInside(root(), p), AccessError) << p;
}

TEST_F(ResolveInside, SiblingWithSamePrefixIsOutside) {
  // <tmp>/root2 starts with the characters of <tmp>/root but is not inside it.
  fs::create_symlink(dir.path() / "root2" / "x.js", dir.path() / "root" / "sib.js");
  EXPECT_THROW(resolveInside(root(), "sib.js"), AccessError);
}

}  // namespace mapfuse::web
