#pragma once
// A private X server for rendering on a machine without a display (a headless server, CI): when
// $DISPLAY is unset and Xvfb is installed, mapfuse starts `Xvfb -displayfd` on a free display,
// points $DISPLAY at it for this process and stops it again when the VirtualDisplay goes away.
// Users then need no `xvfb-run` wrapper.
#include <memory>
#include <string>

namespace mapfuse::render {

class VirtualDisplay {
 public:
  /// Starts Xvfb when this process has no $DISPLAY and `Xvfb` is on PATH; nullptr when a display
  /// is already set or Xvfb is not installed (renderers then say what is missing). Throws
  /// UnavailableError when Xvfb is installed but does not come up. Call it before any thread
  /// starts: it sets $DISPLAY with setenv().
  static std::unique_ptr<VirtualDisplay> startIfNeeded();

  ~VirtualDisplay();
  VirtualDisplay(const VirtualDisplay&) = delete;
  VirtualDisplay& operator=(const VirtualDisplay&) = delete;

  /// ":N", the value $DISPLAY was set to.
  const std::string& display() const { return display_; }

 private:
  VirtualDisplay(int pid, std::string display) : pid_(pid), display_(std::move(display)) {}
  int pid_;
  std::string display_;
};

/// The full path of `name` on $PATH (an executable file), or "" when there is none.
std::string findOnPath(const std::string& name);

}  // namespace mapfuse::render
