#pragma once
// Where the server's stages get keyframes' images (docs/scale.md, "Memory"). A keyframe arrives
// compressed (codec::EncodedKeyframe, a tenth of its decoded size) and stays so: the dense
// refinement, the body carve and the mappers ask for one keyframe at a time and let it go when
// done, so the server holds a few decoded images, not every robot's every keyframe.
//
//   KeyframeStore store;
//   store.add(std::move(encoded));                       // as entries arrive
//   store.check({robot, index});                         // decoded once: a bad one fails here
//   for (std::int64_t i : store.withDepth(robot)) {
//     std::shared_ptr<const Frame> f = store.frame({robot, i});   // decoded (or cached)
//     ...                                                // f released: the image is freed
//   }
//
// The body carve is kept as a mask per keyframe (the depth pixels it cleared) and applied to
// every decode after it, so every stage sees what it saw when the carve edited depth in place.
#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "mapfuse/codec/encoded_keyframe.hpp"
#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/fusion/robot_map.hpp"

namespace mapfuse::fusion {

/// What a stage needs of a keyframe: its depth only (overlap tests, the carve), or its colour
/// too (mapping, registration). A depth-only frame may come with colour (a cached full decode).
enum class ImageNeed { kDepth, kAll };

/// Keyframes' images, read one keyframe at a time. Implementations are safe to read from
/// several threads at once (the mappers run one thread per robot).
class KeyframeImages {
 public:
  virtual ~KeyframeImages() = default;
  /// Indices of `robot`'s keyframes that have depth, ascending (nothing is decoded for this).
  virtual std::vector<std::int64_t> withDepth(int robot) const = 0;
  /// Keyframe `id`'s frame; throws InputError for a keyframe not held. Hold it only while it is
  /// used: the images are freed when the last holder lets go.
  virtual std::shared_ptr<const Frame> frame(const NodeId& id,
                                             ImageNeed need = ImageNeed::kAll) const = 0;
};

/// Over robot maps whose keyframes hold their images (the robots' side, tests): nothing is
/// copied, the frames point into `maps` (which must outlive this).
class MapImages final : public KeyframeImages {
 public:
  explicit MapImages(const std::vector<RobotMap>& maps);
  std::vector<std::int64_t> withDepth(int robot) const override;
  std::shared_ptr<const Frame> frame(const NodeId& id,
                                     ImageNeed need = ImageNeed::kAll) const override;

 private:
  std::map<NodeId, const Frame*> frames_;
};

/// Counters of a KeyframeStore (report.json `memory.keyframes`).
struct KeyframeStoreStats {
  std::size_t keyframes = 0;           ///< held (encoded)
  std::size_t encoded_bytes = 0;       ///< their payload
  std::size_t decodes = 0;             ///< full decodes (check() included)
  std::size_t depth_decodes = 0;       ///< depth-only decodes
  std::size_t cache_hits = 0;          ///< frame() answered from the cache
  std::size_t decoded_now = 0;         ///< decoded frames alive now (cache and holders)
  std::size_t decoded_peak = 0;        ///< the most alive at once
  std::size_t decoded_peak_bytes = 0;  ///< the most image bytes alive at once
  std::size_t masked_keyframes = 0;    ///< keyframes with a carve mask
  std::size_t masked_pixels = 0;       ///< pixels in the masks
};

/// The server's keyframes: kept encoded as received, decoded when a stage asks, with a small
/// cache of the last full decodes (a keyframe decoded to check it is often mapped right after,
/// in a live round) and the carve masks applied. add() and setMask() must not run beside
/// frame(); frame(), withDepth() and stats() may run on several threads at once.
class KeyframeStore final : public KeyframeImages {
 public:
  static constexpr std::size_t kDefaultCache = 8;
  explicit KeyframeStore(std::size_t cache_size = kDefaultCache);
  ~KeyframeStore() override;
  KeyframeStore(const KeyframeStore&) = delete;
  KeyframeStore& operator=(const KeyframeStore&) = delete;

  /// Keyframe e.index of robot e.robot_id, the robot's next one (InputError otherwise).
  void add(codec::EncodedKeyframe e);
  /// Decodes keyframe `id` once (a corrupt one throws the codec's InputError here, not in a later
  /// stage) and from then on lists it in withDepth() when it has depth; returns the thread CPU
  /// milliseconds the decode took.
  double check(const NodeId& id);
  bool checked(const NodeId& id) const;
  /// Keyframes of `robot` held (checked or not).
  std::size_t size(int robot) const;
  /// The encoded keyframe (its stamps and intrinsics without decoding).
  const codec::EncodedKeyframe& encoded(const NodeId& id) const;
  /// Checked and with depth.
  bool hasDepth(const NodeId& id) const;
  /// Checked keyframes with depth.
  std::vector<std::int64_t> withDepth(int robot) const override;
  std::shared_ptr<const Frame> frame(const NodeId& id,
                                     ImageNeed need = ImageNeed::kAll) const override;
  /// Adds `pixels` (row-major depth indices) to keyframe `id`'s carve mask: from now on they are
  /// 0 in every decode of it. The cache is dropped.
  void addMask(const NodeId& id, const std::vector<std::uint32_t>& pixels);
  KeyframeStoreStats stats() const;

 private:
  struct Entry {
    codec::EncodedKeyframe encoded;
    bool checked = false, has_depth = false;
    std::vector<std::uint32_t> mask;  ///< carved depth pixels, ascending
  };
  struct Counters;
  const Entry& entry(const NodeId& id) const;
  std::shared_ptr<const Frame> decode(const Entry& e, ImageNeed need) const;

  std::size_t cache_size_;
  std::map<int, std::vector<Entry>> robots_;
  std::shared_ptr<Counters> counters_;  ///< shared with the decoded frames' deleters
  mutable std::mutex mutex_;            ///< the cache
  mutable std::list<std::pair<NodeId, std::shared_ptr<const Frame>>> cache_;  ///< newest first
};

}  // namespace mapfuse::fusion
