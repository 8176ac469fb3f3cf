#pragma once
// Loop-closure candidates of the keyframe graph (issue 3 item 3): which older keyframes a new
// keyframe is worth verifying against. Two cues, as RGBD-SLAM and ORB-SLAM use them:
//  - place: keyframes whose current estimated pose is near (position within a radius, viewing
//    direction within an angle), since drift is small over a room;
//  - appearance: a bag of visual words (Sivic & Zisserman 2003, tf-idf weighted cosine) over the
//    keyframes' descriptors, which ranks the near candidates and finds far ones after drift.
// The vocabulary is learnt from the first keyframe's descriptors (k-majority for binary
// descriptors, k-means for float ones; seeded, so runs are repeatable). Geometric verification is
// the builder's job (keyframe_graph.hpp).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/registration/feature_set.hpp"

namespace mapfuse::graph {

/// A visual vocabulary: `words` descriptors of one kind and size.
class BowVocabulary {
 public:
  /// Learns up to `words` words from the descriptors of `features` (fewer when it has fewer
  /// descriptors): seeded sampling, then `iterations` rounds of k-majority / k-means.
  void train(const FeatureSet& features, int words, int iterations, unsigned seed);
  bool trained() const { return !words_.empty(); }
  std::size_t size() const { return count_; }
  /// True when `features` has descriptors of the kind and size this vocabulary was learnt from.
  bool compatible(const FeatureSet& features) const;
  /// Word index of each descriptor (nearest word). Requires compatible().
  std::vector<int> quantize(const FeatureSet& features) const;

 private:
  int nearest(const std::uint8_t* descriptor) const;

  DescriptorKind kind_ = DescriptorKind::kBinary;
  int bytes_ = 0;
  std::size_t count_ = 0;
  std::vector<std::uint8_t> words_;  ///< count_ rows of bytes_
};

/// Sparse term-frequency histogram of one keyframe: (word, count), sorted by word.
using BowHistogram = std::vector<std::pair<int, float>>;

/// The keyframes' word histograms and document frequencies, for tf-idf similarity.
class AppearanceIndex {
 public:
  AppearanceIndex(int words, int iterations, unsigned seed)
      : words_(words), iterations_(iterations), seed_(seed) {}

  /// Adds a keyframe (learns the vocabulary on the first usable one). Sets with another
  /// descriptor kind, or without descriptors, get an empty histogram (similarity 0).
  void add(std::int64_t keyframe, const FeatureSet& features);
  /// Histogram of features not (yet) in the index, e.g. a frame to relocalise.
  BowHistogram histogram(const FeatureSet& features) const;
  /// tf-idf cosine similarity in [0, 1] between a histogram and a stored keyframe.
  double similarity(const BowHistogram& query, std::int64_t keyframe) const;
  double similarity(std::int64_t a, std::int64_t b) const;
  const BowHistogram* find(std::int64_t keyframe) const;
  std::size_t size() const { return histograms_.size(); }

 private:
  double weight(int word) const;  ///< idf = log(N / df)

  int words_, iterations_;
  unsigned seed_;
  BowVocabulary vocabulary_;
  std::map<std::int64_t, BowHistogram> histograms_;
  std::vector<int> document_frequency_;
};

struct LoopSearchParams {
  double radius_m = 1.0;          ///< spatial neighbours: camera centres at most this far apart
  double max_angle_deg = 60.0;    ///< ... and viewing directions at most this far apart
  int max_candidates = 3;         ///< K: at most this many candidates per keyframe
  int skip_recent = 2;            ///< N: the most recent keyframes are not loop candidates
  double min_similarity = 0.0;    ///< near candidates need at least this appearance score
  int appearance_candidates = 1;  ///< extra candidates anywhere, by appearance alone
  double min_appearance_similarity = 0.15;  ///< ... when they score at least this
};

/// One candidate: an older keyframe and why it was chosen.
struct LoopCandidate {
  std::int64_t keyframe = 0;
  double distance_m = 0.0;  ///< between the camera centres in the current estimate
  double angle_deg = 0.0;   ///< between the viewing directions
  double similarity = 0.0;  ///< appearance score
  bool near = false;        ///< chosen as a spatial neighbour (else by appearance alone)
};

/// Candidates for `query` among `poses` (keyframe index → T_world_keyframe, indices ascending):
/// every keyframe older than the N most recent ones whose pose is near, best appearance first,
/// then appearance-only ones; at most K in all, none in `exclude`. Deterministic: ties go to the
/// older keyframe.
std::vector<LoopCandidate> findLoopCandidates(
    std::int64_t query, const Eigen::Isometry3d& T_world_query,
    const std::map<std::int64_t, Eigen::Isometry3d>& poses, const AppearanceIndex& appearance,
    const BowHistogram& query_histogram, const LoopSearchParams& params,
    const std::vector<std::int64_t>& exclude = {});

}  // namespace mapfuse::graph
