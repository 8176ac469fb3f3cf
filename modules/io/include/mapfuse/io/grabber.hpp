#pragma once
// Grabber: the source of Frames (DESIGN §1.1). Public non-virtual calls check and count; the
// protected virtual ones do the work (PCL's Filter::filter -> applyFilter pattern).
#include <cstddef>
#include <optional>
#include <string>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse {

/// Outcome of one grab. A corrupt or missing file is not a status: it throws IoError naming the
/// file.
struct GrabResult {
  enum class Status {
    kOk,       ///< `frame` is valid
    kSkipped,  ///< this source frame was dropped (`reason` says why: "no ground-truth pose", ...)
    kEnd,      ///< no more frames
  };
  Status status = Status::kEnd;
  Frame frame;
  std::string reason;
};

class Grabber {
 public:
  static constexpr const char* kInterfaceName = "grabber";
  virtual ~Grabber() = default;

  /// Next frame; sets frame.robot_id to robotId(). Throws IoError on unreadable input.
  GrabResult grab();
  /// Number of frames this grabber will yield (after range and stride), when known.
  std::optional<std::size_t> size() const { return doSize(); }
  /// Human-readable source, e.g. "7-Scenes folder ../shared/data/7scenes-redkitchen (0..999)".
  std::string describe() const { return doDescribe(); }
  /// True for live sources (devices) whose frames arrive whether or not we are ready.
  bool isLive() const { return doIsLive(); }

  void setRobotId(int id) { robot_id_ = id; }
  int robotId() const { return robot_id_; }
  /// Per-step times of this grabber ("color_decode", "depth_decode", ...), for report.json.
  const StageTimes& times() const { return times_; }

 protected:
  virtual GrabResult doGrab() = 0;
  virtual std::optional<std::size_t> doSize() const { return std::nullopt; }
  virtual std::string doDescribe() const = 0;
  virtual bool doIsLive() const { return false; }
  /// Implementations record decode times here (ScopedTimer t(mutableTimes()["depth_decode"])).
  StageTimes& mutableTimes() { return times_; }

 private:
  int robot_id_ = 1;
  StageTimes times_;
};

}  // namespace mapfuse
