#include "mapfuse/web/map_payload.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <set>
#include <string_view>

#include <nlohmann/json.hpp>

#include "mapfuse/core/error.hpp"

namespace mapfuse::web {
namespace {

// The payload is little-endian; so is every machine mapfuse builds on (x86-64, arm64).
template <typename T>
void put(std::string& out, std::size_t offset, const T& v) {
  std::memcpy(out.data() + offset, &v, sizeof(T));
}
template <typename T>
T get(const std::string& in, std::size_t offset) {
  T v;
  std::memcpy(&v, in.data() + offset, sizeof(T));
  return v;
}

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// A point's own hash: its position on a 1 mm grid and its colour, nothing of its index.
std::uint64_t pointHash(const Eigen::Vector3f& p, const std::array<std::uint8_t, 3>& rgb) {
  std::uint64_t h = 0;
  for (int a = 0; a < 3; ++a)
    h = splitmix(h ^ static_cast<std::uint64_t>(std::llround(static_cast<double>(p[a]) * 1e3)));
  return splitmix(h ^ (static_cast<std::uint64_t>(rgb[0]) << 16 | rgb[1] << 8 | rgb[2]));
}

/// Edge of the blocks (metres): a power of two at least half the map's longest side (at most
/// 3 blocks along it, 27 in all), at least 1 m. Every chunk is one draw call, and SwiftShader
/// (software WebGL) pays for each; a growing map keeps its blocks until it doubles in size.
float blockSize(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  const float extent = (hi - lo).maxCoeff();
  float b = 1.0f;
  while (b * 2 < extent) b *= 2;
  return b;
}

}  // namespace

std::size_t MapChunks::points() const {
  std::size_t n = 0;
  for (const auto& c : chunks) n += c.count();
  return n;
}

double sampleFraction(std::size_t n, std::size_t budget) {
  if (n <= budget) return 1.0;
  int k = 1;
  while (std::pow(2.0, -k / 4.0) * static_cast<double>(n) > static_cast<double>(budget)) ++k;
  return std::pow(2.0, -k / 4.0);
}

namespace {

std::array<std::uint8_t, 3> colourOf(const PointCloudRGB& cloud, std::size_t i) {
  const bool has_colors = cloud.colors.size() == cloud.points.size();
  return has_colors ? cloud.colors[i] : std::array<std::uint8_t, 3>{255, 255, 255};
}

/// The kept points (hash, index), by their hash against the sample fraction; more than the
/// budget (the hash is not an exact count) takes the next step down.
std::vector<std::pair<std::uint64_t, std::size_t>> samplePoints(const PointCloudRGB& cloud,
                                                                std::size_t budget) {
  std::vector<std::pair<std::uint64_t, std::size_t>> kept;
  for (double f = sampleFraction(cloud.size(), budget);; f *= std::pow(2.0, -0.25)) {
    kept.clear();
    // f * 2^64, saturated: 18446744073709551615.0 is 2^64 as a double, and converting 2^64 to
    // uint64 is undefined behaviour (UBSan: "outside the range of representable values").
    const double scaled = f * 18446744073709551616.0;
    const std::uint64_t threshold = scaled >= 18446744073709551616.0
                                        ? std::numeric_limits<std::uint64_t>::max()
                                        : static_cast<std::uint64_t>(scaled);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (!cloud.points[i].allFinite()) continue;
      const std::uint64_t h = pointHash(cloud.points[i], colourOf(cloud, i));
      if (f >= 1.0 || h < threshold) kept.emplace_back(h, i);
    }
    if (kept.size() <= budget) return kept;
  }
}

/// A kept point with its chunk as one number (robot, then block x, y, z; 16 bits each).
struct Kept {
  std::uint64_t key, hash;
  std::size_t i;
};

/// The points' chunks of one map: owner, robot names and the block edge.
struct ChunkLayout {
  const PointCloudRGB& cloud;
  const std::vector<int>& owner;
  const std::vector<std::string>& robots;
  float block;

  int robotOf(std::size_t i) const {
    const int o = owner.empty() ? -1 : owner[i];
    return o >= 0 && static_cast<std::size_t>(o) < robots.size() ? o : -1;
  }
  Eigen::Vector3i blockOf(std::size_t i) const {
    return (cloud.points[i] / block).array().floor().cast<int>();
  }

  /// The kept points sorted chunk after chunk, hash order within a chunk (independent of the
  /// storage order).
  std::vector<Kept> order(const std::vector<std::pair<std::uint64_t, std::size_t>>& kept) const {
    std::vector<Kept> order;
    order.reserve(kept.size());
    for (const auto& [h, i] : kept) {
      const Eigen::Vector3i b = blockOf(i);
      std::uint64_t key = static_cast<std::uint64_t>(robotOf(i) + 1);
      for (int a = 0; a < 3; ++a) key = key << 16 | static_cast<std::uint16_t>(b[a] + 32768);
      order.push_back({key, h, i});
    }
    std::sort(order.begin(), order.end(), [](const Kept& x, const Kept& y) {
      return x.key != y.key ? x.key < y.key : x.hash < y.hash;
    });
    return order;
  }

  /// One chunk of the points [first, last) of `order` (all of one key): positions quantised to
  /// 16 bits in the block's cube, colours as RGBA.
  MapChunks::Chunk chunk(const Kept* first, const Kept* last) const {
    const Eigen::Vector3i b = blockOf(first->i);
    const int r = robotOf(first->i);
    MapChunks::Chunk c;
    c.robot = r < 0 ? std::string() : robots[static_cast<std::size_t>(r)];
    c.id = std::to_string(b.x()) + "," + std::to_string(b.y()) + "," + std::to_string(b.z()) + "/" +
           c.robot;
    c.half = block / 2;
    c.centre = (b.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * block;
    const std::size_t n = static_cast<std::size_t>(last - first);
    c.positions.assign(8 * n, '\0');
    c.colours.assign(4 * n, '\xff');
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = first[k].i;
      for (int a = 0; a < 3; ++a) {
        const float q =
            std::clamp((cloud.points[i][a] - c.centre[a]) / c.half, -1.0f, 1.0f) * 32767.0f;
        put(c.positions, 8 * k + 2 * a, static_cast<std::int16_t>(std::lround(q)));
      }
      std::memcpy(c.colours.data() + 4 * k, colourOf(cloud, i).data(), 3);
    }
    c.hash = std::hash<std::string>{}(c.positions) ^
             (std::hash<std::string>{}(c.colours) * 0x9e3779b97f4a7c15ull);
    return c;
  }
};

}  // namespace

MapChunks chunkMap(const PointCloudRGB& cloud, std::size_t budget, const std::vector<int>& owner,
                   const std::vector<std::string>& robots, const std::string& version) {
  if (!owner.empty() && owner.size() != cloud.size())
    throw InputError("map payload: " + std::to_string(owner.size()) + " owners for " +
                     std::to_string(cloud.size()) + " points");
  MapChunks out;
  out.version = version;
  out.total = cloud.size();
  const auto kept = samplePoints(cloud, budget);
  if (kept.empty()) return out;
  out.lo = out.hi = cloud.points[kept[0].second];
  for (const auto& [h, i] : kept) {
    out.lo = out.lo.cwiseMin(cloud.points[i]);
    out.hi = out.hi.cwiseMax(cloud.points[i]);
  }
  const ChunkLayout layout{cloud, owner, robots, blockSize(out.lo, out.hi)};
  const std::vector<Kept> order = layout.order(kept);
  for (std::size_t start = 0; start < order.size();) {
    std::size_t end = start;
    while (end < order.size() && order[end].key == order[start].key) ++end;
    out.chunks.push_back(layout.chunk(order.data() + start, order.data() + end));
    start = end;
  }
  std::sort(out.chunks.begin(), out.chunks.end(),
            [](const auto& x, const auto& y) { return x.id < y.id; });
  return out;
}

std::string mapPayload(const MapChunks& now, const MapChunks* base) {
  std::set<std::pair<std::string, std::uint64_t>> held;
  if (base)
    for (const auto& c : base->chunks) held.emplace(c.id, c.hash);
  nlohmann::json chunks = nlohmann::json::array(), keep = nlohmann::json::array();
  std::vector<const MapChunks::Chunk*> sent;
  std::size_t n = 0;
  for (const auto& c : now.chunks) {
    if (held.count({c.id, c.hash})) {
      keep.push_back(c.id);
      continue;
    }
    chunks.push_back({{"id", c.id},
                      {"robot", c.robot},
                      {"count", c.count()},
                      {"centre", {c.centre.x(), c.centre.y(), c.centre.z()}},
                      {"half", c.half}});
    sent.push_back(&c);
    n += c.count();
  }
  std::string index = nlohmann::json{
      {"version", now.version},
      {"base", base ? base->version : std::string()},
      {"keep", keep},
      {"chunks", chunks}}.dump();
  index.resize((index.size() + 3) / 4 * 4, ' ');
  const std::size_t pos_offset = kMapHeaderBytes + index.size();
  const std::size_t color_offset = pos_offset + 8 * n;
  std::string out(color_offset + 4 * n, '\0');
  std::memcpy(out.data(), kMapMagic, sizeof(kMapMagic));
  put(out, 8, static_cast<std::uint32_t>(n));
  put(out, 12, static_cast<std::uint32_t>(std::min<std::size_t>(now.total, UINT32_MAX)));
  for (int a = 0; a < 3; ++a) {
    put(out, 16 + 4 * a, now.lo[a]);
    put(out, 28 + 4 * a, now.hi[a]);
  }
  put(out, 40, static_cast<std::uint32_t>(index.size()));
  std::memcpy(out.data() + kMapHeaderBytes, index.data(), index.size());
  std::size_t k = 0;
  for (const auto* c : sent) {
    std::memcpy(out.data() + pos_offset + 8 * k, c->positions.data(), c->positions.size());
    std::memcpy(out.data() + color_offset + 4 * k, c->colours.data(), c->colours.size());
    k += c->count();
  }
  return out;
}

std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget,
                             const std::vector<int>& owner,
                             const std::vector<std::string>& robots) {
  return mapPayload(chunkMap(cloud, budget, owner, robots));
}

PointCloudRGB DecodedMap::cloud() const {
  PointCloudRGB out;
  for (const auto& c : chunks) {
    out.points.insert(out.points.end(), c.points.points.begin(), c.points.points.end());
    out.colors.insert(out.colors.end(), c.points.colors.begin(), c.points.colors.end());
  }
  return out;
}

DecodedMap decodeMap(const std::string& payload) {
  if (payload.size() < kMapHeaderBytes || std::memcmp(payload.data(), kMapMagic, 8) != 0)
    throw InputError("map payload: no MFMAP03 header");
  const std::size_t n = get<std::uint32_t>(payload, 8);
  const std::size_t m = get<std::uint32_t>(payload, 40);
  const std::size_t expected = kMapHeaderBytes + m + 12 * n;
  if (m % 4 != 0 || payload.size() != expected)
    throw InputError("map payload: " + std::to_string(payload.size()) + " bytes for " +
                     std::to_string(n) + " points and a " + std::to_string(m) +
                     "-byte index, expected " + std::to_string(expected) +
                     " (and an index of a multiple of 4 bytes)");
  DecodedMap d;
  d.total = get<std::uint32_t>(payload, 12);
  for (int a = 0; a < 3; ++a) {
    d.lo[a] = get<float>(payload, 16 + 4 * a);
    d.hi[a] = get<float>(payload, 28 + 4 * a);
  }
  const std::size_t pos_offset = kMapHeaderBytes + m;
  const std::size_t color_offset = pos_offset + 8 * n;
  try {
    const nlohmann::json j = nlohmann::json::parse(payload.substr(kMapHeaderBytes, m));
    d.version = j.at("version").get<std::string>();
    d.base = j.at("base").get<std::string>();
    d.keep = j.at("keep").get<std::vector<std::string>>();
    std::size_t k = 0;
    for (const auto& c : j.at("chunks")) {
      DecodedMap::Chunk chunk;
      chunk.id = c.at("id").get<std::string>();
      chunk.robot = c.at("robot").get<std::string>();
      const std::size_t count = c.at("count").get<std::size_t>();
      if (count > n - k)
        throw InputError("chunks hold more than the payload's " + std::to_string(n) + " points");
      const auto centre = c.at("centre").get<std::array<float, 3>>();
      const float half = c.at("half").get<float>();
      chunk.points.reserve(count);
      for (std::size_t i = k; i < k + count; ++i) {
        Eigen::Vector3f p;
        for (int a = 0; a < 3; ++a)
          p[a] =
              centre[a] + half * get<std::int16_t>(payload, pos_offset + 8 * i + 2 * a) / 32767.0f;
        chunk.points.points.push_back(p);
        std::array<std::uint8_t, 3> rgb;
        std::memcpy(rgb.data(), payload.data() + color_offset + 4 * i, 3);
        chunk.points.colors.push_back(rgb);
      }
      k += count;
      d.chunks.push_back(std::move(chunk));
    }
    if (k != n)
      throw InputError("chunks hold " + std::to_string(k) + " points, not " + std::to_string(n));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("map payload: bad index: ") + e.what());
  } catch (const InputError& e) {
    throw InputError(std::string("map payload: bad index: ") + e.what());
  }
  return d;
}

DecodedMap applyMapDelta(const DecodedMap& held, const DecodedMap& delta) {
  if (delta.base.empty()) return delta;
  if (delta.base != held.version)
    throw InputError("map delta: its base is version '" + delta.base + "', the page holds '" +
                     held.version + "'");
  DecodedMap out = delta;
  out.base.clear();
  out.keep.clear();
  out.chunks.clear();
  std::map<std::string, const DecodedMap::Chunk*> by_id;
  for (const auto& c : held.chunks) by_id[c.id] = &c;
  for (const auto& id : delta.keep) {
    const auto it = by_id.find(id);
    if (it == by_id.end())
      throw InputError("map delta: keeps chunk '" + id + "', which version '" + held.version +
                       "' does not hold");
    out.chunks.push_back(*it->second);
  }
  out.chunks.insert(out.chunks.end(), delta.chunks.begin(), delta.chunks.end());
  std::sort(out.chunks.begin(), out.chunks.end(),
            [](const auto& a, const auto& b) { return a.id < b.id; });
  return out;
}

PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total,
                               std::vector<MapGroup>* groups) {
  const DecodedMap d = decodeMap(payload);
  if (total) *total = d.total;
  if (groups) {
    groups->clear();
    for (const auto& c : d.chunks) {
      auto g = std::find_if(groups->begin(), groups->end(),
                            [&](const MapGroup& x) { return x.robot == c.robot; });
      if (g == groups->end()) g = groups->insert(groups->end(), MapGroup{c.robot, 0});
      g->count += c.points.size();
    }
  }
  return d.cloud();
}

}  // namespace mapfuse::web
