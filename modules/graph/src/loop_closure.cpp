// Bag of visual words and loop-closure candidate selection (see loop_closure.hpp).
#include "mapfuse/graph/loop_closure.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>

namespace mapfuse::graph {
namespace {

int hamming(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0, i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

float squaredL2(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  const int n = bytes / 4;
  float s = 0.f;
  for (int i = 0; i < n; ++i) {
    float x, y;
    std::memcpy(&x, a + 4 * i, 4);
    std::memcpy(&y, b + 4 * i, 4);
    s += (x - y) * (x - y);
  }
  return s;
}

}  // namespace

// --- BowVocabulary ---------------------------------------------------------------------------

bool BowVocabulary::compatible(const FeatureSet& f) const {
  return trained() && f.kind == kind_ && f.descriptor_bytes == bytes_ && !f.empty();
}

int BowVocabulary::nearest(const std::uint8_t* d) const {
  int best = 0;
  if (kind_ == DescriptorKind::kBinary) {
    int best_d = std::numeric_limits<int>::max();
    for (std::size_t w = 0; w < count_; ++w) {
      const int dist = hamming(d, words_.data() + w * static_cast<std::size_t>(bytes_), bytes_);
      if (dist < best_d) best_d = dist, best = static_cast<int>(w);
    }
  } else {
    float best_d = std::numeric_limits<float>::max();
    for (std::size_t w = 0; w < count_; ++w) {
      const float dist = squaredL2(d, words_.data() + w * static_cast<std::size_t>(bytes_), bytes_);
      if (dist < best_d) best_d = dist, best = static_cast<int>(w);
    }
  }
  return best;
}

std::vector<int> BowVocabulary::quantize(const FeatureSet& f) const {
  std::vector<int> out(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) out[i] = nearest(f.descriptor(i));
  return out;
}

void BowVocabulary::train(const FeatureSet& f, int words, int iterations, unsigned seed) {
  kind_ = f.kind;
  bytes_ = f.descriptor_bytes;
  words_.clear();
  count_ = 0;
  if (f.empty() || bytes_ <= 0 || words <= 0) return;
  // Seeded sample of distinct descriptors as the initial words.
  std::vector<std::size_t> order(f.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  count_ = std::min(order.size(), static_cast<std::size_t>(words));
  for (std::size_t w = 0; w < count_; ++w)
    words_.insert(words_.end(), f.descriptor(order[w]), f.descriptor(order[w]) + bytes_);

  // Lloyd rounds: binary words become the bitwise majority of their members (k-majority, as
  // DBoW2 does for ORB), float words the mean.
  const std::size_t bytes = static_cast<std::size_t>(bytes_);
  for (int it = 0; it < iterations; ++it) {
    const std::vector<int> assignment = quantize(f);
    std::vector<std::size_t> members(count_, 0);
    if (kind_ == DescriptorKind::kBinary) {
      std::vector<int> ones(count_ * bytes * 8, 0);
      for (std::size_t i = 0; i < f.size(); ++i) {
        const auto w = static_cast<std::size_t>(assignment[i]);
        ++members[w];
        const std::uint8_t* d = f.descriptor(i);
        for (std::size_t b = 0; b < bytes * 8; ++b)
          ones[w * bytes * 8 + b] += (d[b / 8] >> (b % 8)) & 1;
      }
      for (std::size_t w = 0; w < count_; ++w) {
        if (members[w] == 0) continue;  // keep the old word
        std::uint8_t* out = words_.data() + w * bytes;
        std::memset(out, 0, bytes);
        for (std::size_t b = 0; b < bytes * 8; ++b)
          if (2 * static_cast<std::size_t>(ones[w * bytes * 8 + b]) > members[w])
            out[b / 8] = static_cast<std::uint8_t>(out[b / 8] | (1u << (b % 8)));
      }
    } else {
      const std::size_t dims = bytes / 4;
      std::vector<double> sum(count_ * dims, 0.0);
      for (std::size_t i = 0; i < f.size(); ++i) {
        const auto w = static_cast<std::size_t>(assignment[i]);
        ++members[w];
        for (std::size_t k = 0; k < dims; ++k) {
          float x;
          std::memcpy(&x, f.descriptor(i) + 4 * k, 4);
          sum[w * dims + k] += x;
        }
      }
      for (std::size_t w = 0; w < count_; ++w) {
        if (members[w] == 0) continue;
        for (std::size_t k = 0; k < dims; ++k) {
          const float x = static_cast<float>(sum[w * dims + k] / static_cast<double>(members[w]));
          std::memcpy(words_.data() + w * bytes + 4 * k, &x, 4);
        }
      }
    }
  }
}

// --- AppearanceIndex -------------------------------------------------------------------------

BowHistogram AppearanceIndex::histogram(const FeatureSet& f) const {
  BowHistogram h;
  if (!vocabulary_.compatible(f)) return h;
  std::vector<int> words = vocabulary_.quantize(f);
  std::sort(words.begin(), words.end());
  for (std::size_t i = 0; i < words.size();) {
    std::size_t j = i;
    while (j < words.size() && words[j] == words[i]) ++j;
    h.emplace_back(words[i], static_cast<float>(j - i));
    i = j;
  }
  return h;
}

void AppearanceIndex::add(std::int64_t keyframe, const FeatureSet& f) {
  if (!vocabulary_.trained() && !f.empty() && f.descriptor_bytes > 0) {
    vocabulary_.train(f, words_, iterations_, seed_);
    document_frequency_.assign(vocabulary_.size(), 0);
  }
  BowHistogram h = histogram(f);
  for (const auto& [word, count] : h) ++document_frequency_[static_cast<std::size_t>(word)];
  histograms_[keyframe] = std::move(h);
}

const BowHistogram* AppearanceIndex::find(std::int64_t keyframe) const {
  const auto it = histograms_.find(keyframe);
  return it == histograms_.end() ? nullptr : &it->second;
}

double AppearanceIndex::weight(int word) const {
  const double n = static_cast<double>(std::max<std::size_t>(histograms_.size(), 1));
  const double df = std::max(1, document_frequency_[static_cast<std::size_t>(word)]);
  return std::log(std::max(n / df, 1.0)) + 1e-3;  // words seen everywhere still count a little
}

double AppearanceIndex::similarity(const BowHistogram& a, std::int64_t keyframe) const {
  const BowHistogram* b = find(keyframe);
  if (!b || a.empty() || b->empty()) return 0.0;
  double dot = 0.0, na = 0.0, nb = 0.0;
  for (const auto& [w, c] : a) na += std::pow(c * weight(w), 2);
  for (const auto& [w, c] : *b) nb += std::pow(c * weight(w), 2);
  for (std::size_t i = 0, j = 0; i < a.size() && j < b->size();) {
    if (a[i].first < (*b)[j].first) {
      ++i;
    } else if ((*b)[j].first < a[i].first) {
      ++j;
    } else {
      const double wt = weight(a[i].first);
      dot += a[i].second * wt * (*b)[j].second * wt;
      ++i, ++j;
    }
  }
  return na > 0 && nb > 0 ? dot / std::sqrt(na * nb) : 0.0;
}

double AppearanceIndex::similarity(std::int64_t a, std::int64_t b) const {
  const BowHistogram* h = find(a);
  return h ? similarity(*h, b) : 0.0;
}

// --- candidates ------------------------------------------------------------------------------

std::vector<LoopCandidate> findLoopCandidates(
    std::int64_t query, const Eigen::Isometry3d& T_world_query,
    const std::map<std::int64_t, Eigen::Isometry3d>& poses, const AppearanceIndex& appearance,
    const BowHistogram& query_histogram, const LoopSearchParams& p,
    const std::vector<std::int64_t>& exclude) {
  std::vector<LoopCandidate> near, far;
  const Eigen::Vector3d z_query = T_world_query.linear().col(2);
  for (const auto& [index, T] : poses) {
    if (index >= query - p.skip_recent) break;  // ascending: the rest are recent
    if (std::find(exclude.begin(), exclude.end(), index) != exclude.end()) continue;
    LoopCandidate c;
    c.keyframe = index;
    c.distance_m = (T.translation() - T_world_query.translation()).norm();
    const double cosine = std::clamp(T.linear().col(2).dot(z_query), -1.0, 1.0);
    c.angle_deg = std::acos(cosine) * 180.0 / M_PI;
    c.similarity = appearance.similarity(query_histogram, index);
    c.near = c.distance_m <= p.radius_m && c.angle_deg <= p.max_angle_deg;
    if (c.near && c.similarity >= p.min_similarity)
      near.push_back(c);
    else if (!c.near && c.similarity >= p.min_appearance_similarity)
      far.push_back(c);
  }
  // Best appearance first; among equals the nearer, then the older keyframe (stable sort).
  const auto better = [](const LoopCandidate& a, const LoopCandidate& b) {
    if (a.similarity != b.similarity) return a.similarity > b.similarity;
    return a.distance_m < b.distance_m;
  };
  std::stable_sort(near.begin(), near.end(), better);
  std::stable_sort(far.begin(), far.end(), better);
  const auto k = static_cast<std::size_t>(std::max(0, p.max_candidates));
  std::vector<LoopCandidate> out;
  const std::size_t extra =
      std::min(far.size(), static_cast<std::size_t>(std::max(0, p.appearance_candidates)));
  const std::size_t from_near = std::min(near.size(), k > extra ? k - extra : 0);
  out.insert(out.end(), near.begin(), near.begin() + static_cast<std::ptrdiff_t>(from_near));
  for (std::size_t i = 0; i < far.size() && out.size() < k; ++i)
    if (i < extra) out.push_back(far[i]);
  // Fill with more near ones when there were fewer far ones than reserved.
  for (std::size_t i = from_near; i < near.size() && out.size() < k; ++i) out.push_back(near[i]);
  return out;
}

}  // namespace mapfuse::graph
