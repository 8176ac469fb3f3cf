#include "mapfuse/fusion/keyframe_images.hpp"

#include <algorithm>
#include <atomic>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse::fusion {

MapImages::MapImages(const std::vector<RobotMap>& maps) {
  for (const RobotMap& m : maps)
    for (const Keyframe& kf : m.keyframes) frames_[{m.robot_id, kf.index}] = &kf.frame;
}

std::vector<std::int64_t> MapImages::withDepth(int robot) const {
  std::vector<std::int64_t> out;
  for (auto it = frames_.lower_bound({robot, INT64_MIN}); it != frames_.end(); ++it) {
    if (it->first.robot != robot) break;
    if (!it->second->depth.empty()) out.push_back(it->first.index);
  }
  return out;
}

std::shared_ptr<const Frame> MapImages::frame(const NodeId& id, ImageNeed) const {
  auto it = frames_.find(id);
  if (it == frames_.end()) throw InputError("keyframe " + id.str() + " is not held");
  return std::shared_ptr<const Frame>(it->second, [](const Frame*) {});  // not owned
}

/// What the store's decoded frames count; their deleters hold it, so it outlives the store.
struct KeyframeStore::Counters {
  std::atomic<std::size_t> decodes{0}, depth_decodes{0}, cache_hits{0};
  std::atomic<std::size_t> alive{0}, peak{0}, alive_bytes{0}, peak_bytes{0};

  static void raise(std::atomic<std::size_t>& peak, std::size_t value) {
    std::size_t seen = peak.load();
    while (value > seen && !peak.compare_exchange_weak(seen, value)) {
    }
  }
};

namespace {

std::size_t imageBytes(const Frame& f) {
  return f.depth.pixelCount() * sizeof(float) + f.color.pixelCount() * 3;
}

}  // namespace

KeyframeStore::KeyframeStore(std::size_t cache_size)
    : cache_size_(cache_size), counters_(std::make_shared<Counters>()) {}

KeyframeStore::~KeyframeStore() = default;

void KeyframeStore::add(codec::EncodedKeyframe e) {
  std::vector<Entry>& kfs = robots_[e.robot_id];
  if (e.index != static_cast<std::int64_t>(kfs.size()))
    throw InputError("keyframe r" + std::to_string(e.robot_id) + ":" + std::to_string(e.index) +
                     " where " + std::to_string(kfs.size()) + " was next");
  Entry entry;
  entry.encoded = std::move(e);
  kfs.push_back(std::move(entry));
}

const KeyframeStore::Entry& KeyframeStore::entry(const NodeId& id) const {
  auto it = robots_.find(id.robot);
  if (it == robots_.end() || id.index < 0 ||
      id.index >= static_cast<std::int64_t>(it->second.size()))
    throw InputError("keyframe " + id.str() + " is not held");
  return it->second[static_cast<std::size_t>(id.index)];
}

double KeyframeStore::check(const NodeId& id) {
  Entry& e = const_cast<Entry&>(entry(id));
  const double cpu0 = threadCpuMs();
  std::shared_ptr<const Frame> f = decode(e, ImageNeed::kAll);  // throws for a bad keyframe
  const double ms = threadCpuMs() - cpu0;
  e.checked = true;
  e.has_depth = !f->depth.empty();
  if (cache_size_ > 0) {
    const std::lock_guard<std::mutex> lock(mutex_);
    cache_.emplace_front(id, std::move(f));
    if (cache_.size() > cache_size_) cache_.pop_back();
  }
  return ms;
}

bool KeyframeStore::checked(const NodeId& id) const {
  return entry(id).checked;
}

std::size_t KeyframeStore::size(int robot) const {
  auto it = robots_.find(robot);
  return it == robots_.end() ? 0 : it->second.size();
}

const codec::EncodedKeyframe& KeyframeStore::encoded(const NodeId& id) const {
  return entry(id).encoded;
}

bool KeyframeStore::hasDepth(const NodeId& id) const {
  auto it = robots_.find(id.robot);
  if (it == robots_.end() || id.index < 0 ||
      id.index >= static_cast<std::int64_t>(it->second.size()))
    return false;
  const Entry& e = it->second[static_cast<std::size_t>(id.index)];
  return e.checked && e.has_depth;
}

std::vector<std::int64_t> KeyframeStore::withDepth(int robot) const {
  std::vector<std::int64_t> out;
  auto it = robots_.find(robot);
  if (it == robots_.end()) return out;
  for (std::size_t i = 0; i < it->second.size(); ++i)
    if (it->second[i].checked && it->second[i].has_depth)
      out.push_back(static_cast<std::int64_t>(i));
  return out;
}

std::shared_ptr<const Frame> KeyframeStore::decode(const Entry& e, ImageNeed need) const {
  auto frame = std::make_unique<Frame>();
  if (need == ImageNeed::kAll || e.encoded.depth.empty()) {
    *frame = codec::decodeKeyframe(e.encoded).frame;
    ++counters_->decodes;
  } else {
    // Depth alone: the header decoded as a keyframe without images, then the depth.
    codec::EncodedKeyframe header;
    header.robot_id = e.encoded.robot_id;
    header.index = e.encoded.index;
    header.sequence = e.encoded.sequence;
    header.timestamp_s = e.encoded.timestamp_s;
    header.intrinsics = e.encoded.intrinsics;
    header.color_intrinsics = e.encoded.color_intrinsics;
    header.T_world_camera_gt = e.encoded.T_world_camera_gt;
    header.depth_units_per_metre = e.encoded.depth_units_per_metre;
    *frame = codec::decodeKeyframe(header).frame;
    if (e.encoded.depth_width != e.encoded.intrinsics.width ||
        e.encoded.depth_height != e.encoded.intrinsics.height)
      throw InputError(frame->source + ": depth size disagrees with the intrinsics");
    frame->depth = codec::decodeDepth(e.encoded.depth.data(), e.encoded.depth.size(),
                                      e.encoded.depth_codec, e.encoded.depth_width,
                                      e.encoded.depth_height, e.encoded.depth_units_per_metre);
    ++counters_->depth_decodes;
  }
  for (std::uint32_t p : e.mask)
    if (p < frame->depth.pixelCount()) frame->depth.data()[p] = 0.0f;
  const std::size_t bytes = imageBytes(*frame);
  Counters& c = *counters_;
  Counters::raise(c.peak, ++c.alive);
  Counters::raise(c.peak_bytes, c.alive_bytes += bytes);
  std::shared_ptr<Counters> counters = counters_;
  return std::shared_ptr<const Frame>(frame.release(), [counters, bytes](const Frame* f) {
    --counters->alive;
    counters->alive_bytes -= bytes;
    delete f;
  });
}

std::shared_ptr<const Frame> KeyframeStore::frame(const NodeId& id, ImageNeed need) const {
  const Entry& e = entry(id);
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = cache_.begin(); it != cache_.end(); ++it)
      if (it->first == id) {
        ++counters_->cache_hits;
        cache_.splice(cache_.begin(), cache_, it);  // the newest now
        return cache_.front().second;
      }
  }
  std::shared_ptr<const Frame> f = decode(e, need);
  // Only full decodes are kept: they answer both needs.
  if (need == ImageNeed::kAll && cache_size_ > 0) {
    const std::lock_guard<std::mutex> lock(mutex_);
    cache_.emplace_front(id, f);
    if (cache_.size() > cache_size_) cache_.pop_back();
  }
  return f;
}

void KeyframeStore::addMask(const NodeId& id, const std::vector<std::uint32_t>& pixels) {
  if (pixels.empty()) return;
  Entry& e = const_cast<Entry&>(entry(id));
  e.mask.insert(e.mask.end(), pixels.begin(), pixels.end());
  std::sort(e.mask.begin(), e.mask.end());
  e.mask.erase(std::unique(e.mask.begin(), e.mask.end()), e.mask.end());
  const std::lock_guard<std::mutex> lock(mutex_);
  cache_.clear();
}

KeyframeStoreStats KeyframeStore::stats() const {
  KeyframeStoreStats s;
  for (const auto& [robot, kfs] : robots_)
    for (const Entry& e : kfs) {
      ++s.keyframes;
      s.encoded_bytes += e.encoded.depth.size() + e.encoded.color.size();
      s.masked_keyframes += e.mask.empty() ? 0 : 1;
      s.masked_pixels += e.mask.size();
    }
  s.decodes = counters_->decodes;
  s.depth_decodes = counters_->depth_decodes;
  s.cache_hits = counters_->cache_hits;
  s.decoded_now = counters_->alive;
  s.decoded_peak = counters_->peak;
  s.decoded_peak_bytes = counters_->peak_bytes;
  return s;
}

}  // namespace mapfuse::fusion
