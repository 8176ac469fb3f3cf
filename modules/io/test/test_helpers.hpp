#pragma once
// Helpers shared by the io tests.
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/grabber.hpp"

namespace mapfuse::io::testing {

inline void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

/// The message of the IoError `f` throws (a test failure when it throws nothing).
template <class F>
std::string ioErrorOf(F&& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected IoError";
  return "";
}

/// Creates a registered grabber from YAML `{type: T, params: {...}}` text, as a pipeline would.
inline std::unique_ptr<Grabber> makeGrabber(const std::string& yaml) {
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg = Config::fromString(yaml, "<test>");
  return registry.of<Grabber>().create(cfg, parseStageSpec(cfg, cfg.root(), "grabber"));
}

/// All frames of a grabber.
inline std::vector<Frame> grabAll(Grabber& g) {
  std::vector<Frame> out;
  for (GrabResult r = g.grab(); r.status != GrabResult::Status::kEnd; r = g.grab()) {
    EXPECT_EQ(r.status, GrabResult::Status::kOk) << r.reason;
    out.push_back(std::move(r.frame));
  }
  return out;
}

}  // namespace mapfuse::io::testing
