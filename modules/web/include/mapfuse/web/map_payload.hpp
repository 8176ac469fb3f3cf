#pragma once
// The fused map as the viewer receives it (/api/map): coloured points downsampled to a point
// budget, quantised to 16 bits per coordinate inside their bounding box, and ordered by the robot
// each is drawn with (point_owners.hpp), so the page hides a robot's points by not drawing its
// range (docs/viewer.md, "Map payload"):
//
//   offset  size      field (little-endian)
//   0       8         magic "MFMAP02\0"
//   8       4         uint32 n: points in this payload
//   12      4         uint32 total: points in the map before downsampling
//   16      12        float32 lo[3]: bounding box minimum (metres, map frame)
//   28      12        float32 hi[3]: bounding box maximum
//   40      4         uint32 m: bytes of the index
//   44      m         index, JSON (UTF-8, space-padded to a multiple of 4 bytes):
//                     {"groups": [{"robot": NAME, "count": K}, ...]}: consecutive ranges of
//                     points, in order, summing to n; robot "" = no robot known
//   44+m    6n        int16 q[3n]: x = c + h * q / 32767 with c = (lo+hi)/2, h = (hi-lo)/2
//   44+m+6n 3n        uint8 rgb[3n]
//
// 9 bytes a point; the quantisation step is (hi-lo)/65534 (0.1 mm across a 6 m room).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::web {

inline constexpr std::size_t kMapHeaderBytes = 44;  ///< before the index
inline constexpr char kMapMagic[8] = {'M', 'F', 'M', 'A', 'P', '0', '2', '\0'};

/// A range of the payload's points drawn with one robot.
struct MapGroup {
  std::string robot;  ///< "" = no robot known
  std::size_t count = 0;
  bool operator==(const MapGroup& o) const { return robot == o.robot && count == o.count; }
};

/// How many points of `n` a budget keeps (all of them when n <= budget).
std::size_t downsampledCount(std::size_t n, std::size_t budget);

/// Encodes at most `budget` points of `cloud`, evenly spread over its storage order
/// (deterministic; white where it has no colours). `owner[i]` (same size as the cloud, or empty:
/// no robot known) is point i's index in `robots`, or -1.
std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget,
                             const std::vector<int>& owner = {},
                             const std::vector<std::string>& robots = {});

/// The inverse of encodeMapPayload, up to the quantisation, in payload order; throws InputError on
/// a malformed payload. `total` receives the header's point count before downsampling, `groups`
/// the index.
PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total = nullptr,
                               std::vector<MapGroup>* groups = nullptr);

}  // namespace mapfuse::web
