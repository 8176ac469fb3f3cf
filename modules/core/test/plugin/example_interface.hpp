#pragma once
// A test-only stage interface used by registry_test and the example plugin library.
#include <string>

#include "mapfuse/core/params.hpp"

namespace mapfuse::test {

class Greeter {
 public:
  static constexpr const char* kInterfaceName = "greeter";
  virtual ~Greeter() = default;
  std::string greet(const std::string& who) const { return doGreet(who); }

 protected:
  virtual std::string doGreet(const std::string& who) const = 0;
};

struct LoudGreeterParams {
  int repeat = 1;  ///< how many exclamation marks
  template <class V>
  void visit(V& v) {
    v.param("repeat", repeat, "", "Number of exclamation marks.");
  }
  std::string validate() const { return repeat >= 1 ? "" : "repeat must be >= 1"; }
};

class LoudGreeter final : public Greeter {
 public:
  using Params = LoudGreeterParams;
  explicit LoudGreeter(Params p) : p_(p) {}

 protected:
  std::string doGreet(const std::string& who) const override {
    std::string out = "HELLO " + who;
    for (auto& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return out + std::string(static_cast<std::size_t>(p_.repeat), '!');
  }

 private:
  Params p_;
};

}  // namespace mapfuse::test
