#pragma once
// The fused map as the viewer receives it (/api/map): coloured points downsampled to a point
// budget, cut into chunks (one cubic block of space and one robot each, point_owners.hpp), each
// point quantised to 16 bits per coordinate inside its block (docs/formats.md, "Viewer map
// payload"):
//
//   offset  size      field (little-endian)
//   0       8         magic "MFMAP03\0"
//   8       4         uint32 n: points in this payload
//   12      4         uint32 total: points in the map before downsampling
//   16      12        float32 lo[3]: bounding box minimum of the map's kept points (metres)
//   28      12        float32 hi[3]: bounding box maximum
//   40      4         uint32 m: bytes of the index
//   44      m         index, JSON (UTF-8, space-padded to a multiple of 4 bytes):
//                     {"version": V, "base": B, "keep": [ID, ...],
//                      "chunks": [{"id", "robot", "count", "centre": [x,y,z], "half"}, ...]}
//   44+m    8n        int16 q[4n]: x y z 0 of each point, chunk after chunk:
//                     x = centre + half * q / 32767
//   44+m+8n 4n        uint8 rgba[4n] (a = 255)
//
// Four components a point (12 bytes): WebGL takes them as they are; three-component int16 and
// uint8 attributes are converted by the browser's GPU process (ANGLE) on every upload.
//
// A delta ("base" not empty) holds only the chunks that changed since version `base`; the
// chunks of `base` named in "keep" stay, every other chunk of `base` goes. Chunks stay the same
// bytes from one version of a growing map to the next: a point is kept by a hash of its own
// position and colour against a fraction that moves in steps (sampleFraction), and a chunk's
// points are sorted by that hash.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::web {

inline constexpr std::size_t kMapHeaderBytes = 44;  ///< before the index
inline constexpr char kMapMagic[8] = {'M', 'F', 'M', 'A', 'P', '0', '3', '\0'};

/// The map of one version, chunked and encoded: what payloads are assembled from.
struct MapChunks {
  struct Chunk {
    std::string id;     ///< "bx,by,bz/robot" (robot "" = no robot known)
    std::string robot;  ///< "" = no robot known
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    float half = 0;          ///< half the block's edge (metres)
    std::string positions;   ///< 8 bytes a point
    std::string colours;     ///< 4 bytes a point
    std::uint64_t hash = 0;  ///< of positions and colours
    std::size_t count() const { return positions.size() / 8; }
  };
  std::string version;    ///< the map's version (the page sends it back as ?since=)
  std::size_t total = 0;  ///< points in the map before downsampling
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  std::vector<Chunk> chunks;  ///< sorted by id
  std::size_t points() const;
};

/// The fraction of `n` points a budget keeps: 1 when n <= budget, else the largest 2^(-k/4)
/// whose share of n is within the budget (so it changes only when the map grew by 19 %).
double sampleFraction(std::size_t n, std::size_t budget);

/// Chunks at most `budget` points of `cloud` (non-finite points dropped; white where it has no
/// colours). `owner[i]` (same size as the cloud, or empty: no robot known) is point i's index in
/// `robots`, or -1. Deterministic, and independent of the cloud's storage order.
MapChunks chunkMap(const PointCloudRGB& cloud, std::size_t budget, const std::vector<int>& owner,
                   const std::vector<std::string>& robots, const std::string& version = "");

/// The payload of `now`: every chunk; or with `base` (an earlier version of the same map), a
/// delta: only the chunks not in `base` with the same bytes.
std::string mapPayload(const MapChunks& now, const MapChunks* base = nullptr);

/// encodeMapPayload(cloud, budget, ...) == mapPayload(chunkMap(cloud, budget, ...)).
std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget,
                             const std::vector<int>& owner = {},
                             const std::vector<std::string>& robots = {});

/// A payload read back (positions dequantised).
struct DecodedMap {
  struct Chunk {
    std::string id, robot;
    PointCloudRGB points;
  };
  std::string version, base;
  std::vector<std::string> keep;
  std::size_t total = 0;
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  std::vector<Chunk> chunks;
  PointCloudRGB cloud() const;  ///< every chunk's points, in order
};

/// Throws InputError, naming what is wrong, on a malformed payload.
DecodedMap decodeMap(const std::string& payload);
/// What a page holding `held` has after applying `delta` (a full payload replaces it). Throws
/// InputError when the delta's base is not `held`'s version or keeps a chunk `held` lacks.
DecodedMap applyMapDelta(const DecodedMap& held, const DecodedMap& delta);

/// A robot's share of a payload's points.
struct MapGroup {
  std::string robot;  ///< "" = no robot known
  std::size_t count = 0;
  bool operator==(const MapGroup& o) const { return robot == o.robot && count == o.count; }
};

/// decodeMap's points; `total` receives the map's point count before downsampling, `groups`
/// the points per robot (robots in the order of their first chunk).
PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total = nullptr,
                               std::vector<MapGroup>* groups = nullptr);

}  // namespace mapfuse::web
