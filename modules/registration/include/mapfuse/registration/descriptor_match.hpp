#pragma once
// Descriptor matching outside a registration: how many of a frame's descriptors find a
// ratio-test match in another set (e.g. a peer keyframe's summary, for appearance links). The
// binary case runs on the keypoint front-end's Hamming k-NN (popcnt), the one registration
// itself uses.
#include <cstddef>
#include <cstdint>

#include "mapfuse/registration/feature_set.hpp"

namespace mapfuse {

/// Of the first `max_query` descriptors of `query`, how many have a match among `rows`
/// descriptors of the same kind and size (`target`, rows back to back) that passes Lowe's ratio
/// test (best < ratio * second best) and, for binary descriptors, best <= max_hamming bits.
/// Binary: Hamming distance; float: L2. 0 when `rows` < 2.
int countRatioTestMatches(const FeatureSet& query, const std::uint8_t* target, std::size_t rows,
                          double ratio, int max_query, int max_hamming = 64);

}  // namespace mapfuse
