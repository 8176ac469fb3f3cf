#pragma once
// The fused map as the viewer receives it (/api/map): coloured points downsampled to a point
// budget and quantised to 16 bits per coordinate inside their bounding box (docs/formats.md):
//
//   offset  size      field (little-endian)
//   0       8         magic "MFMAP01\0"
//   8       4         uint32 n: points in this payload
//   12      4         uint32 total: points in the map before downsampling
//   16      12        float32 lo[3]: bounding box minimum (metres, map frame)
//   28      12        float32 hi[3]: bounding box maximum
//   40      6n        int16 q[3n]: x = c + h * q / 32767 with c = (lo+hi)/2, h = (hi-lo)/2
//   40+6n   3n        uint8 rgb[3n]
//
// 9 bytes a point; the quantisation step is (hi-lo)/65534 (0.1 mm across a 6 m room).
#include <cstddef>
#include <cstdint>
#include <string>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::web {

inline constexpr std::size_t kMapHeaderBytes = 40;
inline constexpr char kMapMagic[8] = {'M', 'F', 'M', 'A', 'P', '0', '1', '\0'};

/// Indices of at most `budget` points of `n`, evenly spread over the map's storage order
/// (deterministic; all of them when n <= budget).
std::size_t downsampledCount(std::size_t n, std::size_t budget);

/// Encodes at most `budget` points of `cloud` (white where it has no colours).
std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget);

/// The inverse of encodeMapPayload, up to the quantisation; throws InputError on a malformed
/// payload. `total` receives the header's point count before downsampling.
PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total = nullptr);

}  // namespace mapfuse::web
