// Pipeline YAML: Config::fromString (variable expansion, --set overrides), then parsePipeline and
// validatePipeline with every built-in plugin registered. Input: the YAML, then optional
// "=====" parts, each one --set override ("key.path=value").
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  static const bool quiet = [] {
    setLogLevel("off");
    return true;
  }();
  (void)quiet;
  const auto parts = fuzz::splitParts(fuzz::asText(data, size), 4);
  std::vector<std::string> overrides;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    std::string o(parts[i]);
    while (!o.empty() && o.back() == '\n') o.pop_back();
    overrides.push_back(o);
  }
  fuzz::expectOnlyTypedErrors([&] {
    const Config cfg = Config::fromString(std::string(parts[0]), "fuzz.yaml", overrides);
    // `plugins:` would dlopen whatever path the fuzzer spells; loading code is not parsing.
    if (cfg.root().IsMap() && cfg.root()["plugins"]) return;
    PluginRegistry registry;
    registerBuiltins(registry);
    validatePipeline(cfg, registry);
  });
  return 0;
}
