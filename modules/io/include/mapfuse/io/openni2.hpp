#pragma once
// Grabber `openni2`: a live OpenNI2 device (Kinect v1, Xtion, ...) or an `.oni` recording.
// Depth arrives in millimetres (or 100 um) and is converted to metres; with `registration` the
// device maps depth onto the colour image. Intrinsics come from the depth stream's field of view
// (fx = width / (2 tan(hfov / 2))). OpenNI2 is an optional dependency: without it (or without a
// device) constructing this grabber throws UnavailableError with the reason; a missing or
// unreadable .oni file throws IoError naming it.
#include <memory>
#include <string>

#include "mapfuse/io/grabber.hpp"

namespace mapfuse::io {

struct OpenNI2Params {
  std::string uri;  ///< device URI, a path to an .oni file, or "" for the first device
  bool registration = true;
  bool load_color = true;
  int timeout_ms = 2000;
  int max_frames = -1;  ///< stop after this many frames (-1: never for devices, end of file)

  template <class V>
  void visit(V& v) {
    v.param("uri", uri, "", "Device URI or .oni recording; '' opens the first device.");
    v.param("registration", registration, "", "Let the device register depth to colour.");
    v.param("load_color", load_color, "", "Read the colour stream (false: depth only).");
    v.param("timeout_ms", timeout_ms, "ms", "Longest wait for a frame before a skipped grab.");
    v.param("max_frames", max_frames, "", "Stop after this many frames; -1 for no limit.");
  }
  std::string validate() const;
};

/// True when this build has OpenNI2 support.
bool openni2Available();

class OpenNI2Grabber final : public Grabber {
 public:
  using Params = OpenNI2Params;
  /// Opens the device or file. Throws IoError (file missing/unreadable) or UnavailableError.
  explicit OpenNI2Grabber(Params params);
  ~OpenNI2Grabber() override;

 protected:
  GrabResult doGrab() override;
  std::optional<std::size_t> doSize() const override;
  std::string doDescribe() const override;
  bool doIsLive() const override;

 private:
  struct Impl;
  Params p_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::io
