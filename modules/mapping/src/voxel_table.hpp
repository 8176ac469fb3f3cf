#pragma once
// Open-addressing hash table (linear probing, power-of-two capacity, load <= 3/4) from packed voxel
// keys to voxel accumulators. A slot is 32 bytes and holds key and sums, so a lookup touches one
// cache line and there is no per-voxel allocation. On one frame (cache-resident) it is as fast
// as std::unordered_map (voxel_bench); on a whole replay it needs 32-85 bytes per voxel where
// std::unordered_map needs a ~56-byte node plus a bucket pointer, and page faults, not lookups,
// dominated until the table moved to huge pages.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace mapfuse::mapping::detail {

/// Packs integer voxel coordinates (each in [-2^20, 2^20)) into 63 bits; x is most significant so
/// sorting by key orders voxels by x, then y, then z.
constexpr int kKeyBits = 21;
constexpr std::int64_t kKeyOffset = std::int64_t{1} << (kKeyBits - 1);
constexpr std::uint64_t kKeyMask = (std::uint64_t{1} << kKeyBits) - 1;
constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};  // unreachable: packed keys use 63 bits

inline bool keyInRange(std::int64_t i) {
  return i >= -kKeyOffset && i < kKeyOffset;
}

inline std::uint64_t packKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  return (static_cast<std::uint64_t>(x + kKeyOffset) << (2 * kKeyBits)) |
         (static_cast<std::uint64_t>(y + kKeyOffset) << kKeyBits) |
         static_cast<std::uint64_t>(z + kKeyOffset);
}

inline void unpackKey(std::uint64_t key, std::int64_t& x, std::int64_t& y, std::int64_t& z) {
  x = static_cast<std::int64_t>((key >> (2 * kKeyBits)) & kKeyMask) - kKeyOffset;
  y = static_cast<std::int64_t>((key >> kKeyBits) & kKeyMask) - kKeyOffset;
  z = static_cast<std::int64_t>(key & kKeyMask) - kKeyOffset;
}

/// Colour sums of the three channels in one word, 21 bits each (R low, then G, then B), so
/// adding a colour is one integer add. Holds up to 8224 points of 255 per channel.
constexpr int kColorBits = 21;
inline std::uint64_t packColor(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  return std::uint64_t{r} | (std::uint64_t{g} << kColorBits) | (std::uint64_t{b} << 2 * kColorBits);
}
inline std::uint32_t colorChannel(std::uint64_t packed, int c) {
  return static_cast<std::uint32_t>((packed >> (c * kColorBits)) & ((1u << kColorBits) - 1));
}
/// Halves each channel sum (the bit each channel would receive from the next is masked off).
inline std::uint64_t halveColor(std::uint64_t packed) {
  constexpr std::uint64_t kCarry = (std::uint64_t{1} << (kColorBits - 1)) |
                                   (std::uint64_t{1} << (2 * kColorBits - 1)) |
                                   (std::uint64_t{1} << (3 * kColorBits - 1));
  return (packed >> 1) & ~kCarry;
}

/// What one voxel accumulates: 32 bytes, so slots never straddle a cache line. Offsets are
/// relative to the voxel's minimum corner, in voxel units ([0, 1) per point), so float keeps its
/// precision anywhere in the ±10 km range.
struct Voxel {
  std::uint64_t key = kEmptyKey;
  float sum_dx = 0.f, sum_dy = 0.f, sum_dz = 0.f;
  std::uint32_t count = 0;
  std::uint64_t rgb = 0;  ///< packColor sums, or the latest colour in "latest" mode
};
static_assert(sizeof(Voxel) == 32, "one voxel slot should be 32 bytes");

/// A zero-initialised array of empty slots. Large tables ask for transparent huge pages: a map of
/// millions of voxels spans hundreds of MB, and with 4 KiB pages nearly every lookup would also
/// miss the TLB (and the first touch of each page is a page fault).
class SlotArray {
 public:
  SlotArray() = default;
  explicit SlotArray(std::size_t n) : size_(n) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    std::size_t bytes = n * sizeof(Voxel);
    const std::size_t align = bytes >= kHuge ? kHuge : 64;  // slots never straddle lines
    bytes = (bytes + align - 1) / align * align;
    void* p = std::aligned_alloc(align, bytes);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (align == kHuge) madvise(p, bytes, MADV_HUGEPAGE);  // a hint; failure is harmless
#endif
    data_.reset(static_cast<Voxel*>(p));
    std::uninitialized_fill_n(data_.get(), n, Voxel{});
  }
  std::size_t size() const {
    return size_;
  }
  Voxel* data() {
    return data_.get();
  }
  const Voxel* data() const {
    return data_.get();
  }
  Voxel& operator[](std::size_t i) {
    return data_[i];
  }
  const Voxel& operator[](std::size_t i) const {
    return data_[i];
  }

 private:
  struct Free {
    void operator()(Voxel* p) const { std::free(p); }
  };
  std::unique_ptr<Voxel[], Free> data_;
  std::size_t size_ = 0;
};

class VoxelTable {
 public:
  VoxelTable() { clear(); }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }
  std::size_t memoryBytes() const { return slots_.size() * sizeof(Voxel); }
  const Voxel* begin() const { return slots_.data(); }
  const Voxel* end() const { return slots_.data() + slots_.size(); }

  void clear() {
    slots_ = SlotArray(kInitialCapacity);
    mask_ = kInitialCapacity - 1;
    size_ = 0;
  }

  /// Grows the table (never shrinks it) so that `voxels` voxels fit without a rehash.
  void reserve(std::size_t voxels) {
    std::size_t capacity = slots_.size();
    while (kMaxLoadDen * voxels > kMaxLoadNum * capacity) capacity *= 2;
    if (capacity != slots_.size()) rehash(capacity);
  }

  /// Hints the cache to load the slot where a lookup of `key` starts (a few points ahead).
  void prefetch(std::uint64_t key) const { __builtin_prefetch(&slots_[hash(key) & mask_]); }

  /// The voxel of `key`, or null when the table has none.
  Voxel* find(std::uint64_t key) {
    std::size_t i = hash(key) & mask_;
    for (;;) {
      Voxel& v = slots_[i];
      if (v.key == key) return &v;
      if (v.key == kEmptyKey) return nullptr;
      i = (i + 1) & mask_;
    }
  }

  /// The voxel of `key`, created empty when new. A reference stays valid until the next call.
  Voxel& findOrInsert(std::uint64_t key) {
    std::size_t i = hash(key) & mask_;
    for (;;) {
      Voxel& v = slots_[i];
      if (v.key == key) return v;
      if (v.key == kEmptyKey) break;
      i = (i + 1) & mask_;
    }
    if (kMaxLoadDen * (size_ + 1) > kMaxLoadNum * slots_.size()) {
      rehash(2 * slots_.size());
      i = hash(key) & mask_;
      while (slots_[i].key != kEmptyKey) i = (i + 1) & mask_;
    }
    ++size_;
    slots_[i].key = key;
    return slots_[i];
  }

 private:
  static constexpr std::size_t kInitialCapacity = 1024;
  // Linear probing stays short up to 3/4 load with a well-mixed hash; measured on the 7-Scenes
  // replay, 3/4 is as fast as 1/2 and halves the memory.
  static constexpr std::size_t kMaxLoadNum = 3, kMaxLoadDen = 4;

  static std::size_t mix(std::uint64_t k) {
    // Murmur3 finaliser: cheap and mixes every key bit into the low bits used as the index.
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ULL;
    k ^= k >> 33;
    return static_cast<std::size_t>(k);
  }
  // A spatially coherent variant (hash of the 4x4x4 block plus the place in the block) measured
  // no faster on the replay, so the plain mix it is.
  static std::size_t hash(std::uint64_t k) { return mix(k); }

  void rehash(std::size_t capacity) {
    SlotArray old(capacity);
    std::swap(old, slots_);
    mask_ = capacity - 1;
    for (std::size_t j = 0; j < old.size(); ++j) {
      const Voxel& v = old[j];
      if (v.key == kEmptyKey) continue;
      std::size_t i = hash(v.key) & mask_;
      while (slots_[i].key != kEmptyKey) i = (i + 1) & mask_;
      slots_[i] = v;
    }
  }

  SlotArray slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

}  // namespace mapfuse::mapping::detail
