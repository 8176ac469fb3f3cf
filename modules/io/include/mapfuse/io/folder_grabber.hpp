#pragma once
// The part every grabber of a recorded folder shares (7-Scenes, Redwood, TUM): the frames it
// yields are a list chosen when it opens the folder (the range and stride), taken in order.
#include <cstddef>
#include <optional>
#include <vector>

#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io {

/// `Index` is what names a frame of the folder (a frame number or a position in its list).
template <class Index>
class FolderGrabber : public Grabber {
 protected:
  std::optional<std::size_t> doSize() const override { return selected_.size(); }
  /// The next selected frame; nullopt after the last.
  std::optional<Index> nextSelected() {
    if (next_ >= selected_.size()) return std::nullopt;
    return selected_[next_++];
  }

  std::vector<Index> selected_;  ///< the frames to yield, in order
  ImageDecoder decoder_;         ///< reuses decode buffers from frame to frame

 private:
  std::size_t next_ = 0;
};

}  // namespace mapfuse::io
