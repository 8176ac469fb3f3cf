#pragma once
// Open-addressing hash map (linear probing, power-of-two capacity, load <= 1/2) from 64-bit keys
// to 32-bit indices: TSDF blocks by packed block coordinates, mesh vertices by edge. A slot is 16
// bytes, so a probe sequence stays in one or two cache lines.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mapfuse::mapping::detail {

class KeyIndexMap {
 public:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  static constexpr std::uint32_t kNone = ~std::uint32_t{0};

  explicit KeyIndexMap(std::size_t expected = 512) { reserve(expected); }

  std::size_t size() const { return size_; }
  std::size_t memoryBytes() const { return slots_.capacity() * sizeof(Slot); }
  void clear() {
    slots_.assign(slots_.size(), Slot{});
    size_ = 0;
  }
  void reserve(std::size_t n) {
    std::size_t cap = 16;
    while (cap < 2 * n) cap *= 2;
    if (cap > slots_.size()) rehash(cap);
  }

  std::uint32_t find(std::uint64_t key) const {
    for (std::size_t i = mix(key) & mask_;; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.key == key) return s.value;
      if (s.key == kEmpty) return kNone;
    }
  }
  /// The index stored for `key`; when absent, stores `value` and returns it. `inserted` says which.
  std::uint32_t findOrInsert(std::uint64_t key, std::uint32_t value, bool& inserted) {
    std::size_t i = mix(key) & mask_;
    for (;; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.key == key) {
        inserted = false;
        return s.value;
      }
      if (s.key == kEmpty) break;
    }
    inserted = true;
    if (2 * (size_ + 1) > slots_.size()) {
      rehash(2 * slots_.size());
      i = mix(key) & mask_;
      while (slots_[i].key != kEmpty) i = (i + 1) & mask_;
    }
    slots_[i] = {key, value};
    ++size_;
    return value;
  }

 private:
  struct Slot {
    std::uint64_t key = kEmpty;
    std::uint32_t value = kNone;
  };
  static std::size_t mix(std::uint64_t k) {  // Murmur3 finaliser
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ULL;
    k ^= k >> 33;
    return static_cast<std::size_t>(k);
  }
  void rehash(std::size_t capacity) {
    std::vector<Slot> old(capacity);
    old.swap(slots_);
    mask_ = capacity - 1;
    for (const Slot& s : old) {
      if (s.key == kEmpty) continue;
      std::size_t i = mix(s.key) & mask_;
      while (slots_[i].key != kEmpty) i = (i + 1) & mask_;
      slots_[i] = s;
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

}  // namespace mapfuse::mapping::detail
