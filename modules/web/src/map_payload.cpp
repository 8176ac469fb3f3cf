#include "mapfuse/web/map_payload.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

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

}  // namespace

std::size_t downsampledCount(std::size_t n, std::size_t budget) {
  return std::min(n, budget);
}

std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget,
                             const std::vector<int>& owner,
                             const std::vector<std::string>& robots) {
  if (!owner.empty() && owner.size() != cloud.size())
    throw InputError("map payload: " + std::to_string(owner.size()) + " owners for " +
                     std::to_string(cloud.size()) + " points");
  const std::size_t total = cloud.size();
  const std::size_t n = downsampledCount(total, budget);
  // Payload point k comes from point floor(k * total / n): evenly spread, deterministic; then
  // the kept points are ordered by robot (stable: storage order within a robot).
  std::vector<std::size_t> kept(n);
  for (std::size_t k = 0; k < n; ++k)
    kept[k] = static_cast<std::size_t>((static_cast<unsigned __int128>(k) * total) / n);
  auto group_of = [&](std::size_t i) {
    const int o = owner.empty() ? -1 : owner[i];
    return o >= 0 && static_cast<std::size_t>(o) < robots.size() ? o : -1;
  };
  // -1 (no robot) sorts first; its range is drawn whatever is switched off.
  std::stable_sort(kept.begin(), kept.end(),
                   [&](std::size_t a, std::size_t b) { return group_of(a) < group_of(b); });
  nlohmann::json groups = nlohmann::json::array();
  for (std::size_t k = 0; k < n;) {
    const int g = group_of(kept[k]);
    std::size_t e = k;
    while (e < n && group_of(kept[e]) == g) ++e;
    groups.push_back(
        {{"robot", g < 0 ? std::string() : robots[static_cast<std::size_t>(g)]}, {"count", e - k}});
    k = e;
  }
  std::string index = nlohmann::json{{"groups", groups}}.dump();
  index.resize((index.size() + 3) / 4 * 4, ' ');

  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  bool first = true;
  for (std::size_t i : kept) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite()) continue;
    lo = first ? p : lo.cwiseMin(p);
    hi = first ? p : hi.cwiseMax(p);
    first = false;
  }
  const std::size_t pos_offset = kMapHeaderBytes + index.size();
  const std::size_t color_offset = pos_offset + 6 * n;
  std::string out(color_offset + 3 * n, '\0');
  std::memcpy(out.data(), kMapMagic, sizeof(kMapMagic));
  put(out, 8, static_cast<std::uint32_t>(n));
  put(out, 12, static_cast<std::uint32_t>(std::min<std::size_t>(total, UINT32_MAX)));
  for (int a = 0; a < 3; ++a) {
    put(out, 16 + 4 * a, lo[a]);
    put(out, 28 + 4 * a, hi[a]);
  }
  put(out, 40, static_cast<std::uint32_t>(index.size()));
  std::memcpy(out.data() + kMapHeaderBytes, index.data(), index.size());
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  const Eigen::Vector3f h = (0.5f * (hi - lo)).cwiseMax(1e-9f);
  const bool has_colors = cloud.colors.size() == cloud.points.size();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = kept[k];
    Eigen::Vector3f p = cloud.points[i];
    if (!p.allFinite()) p = c;  // a NaN point is drawn at the centre rather than breaking the box
    for (int a = 0; a < 3; ++a) {
      const float q = std::clamp((p[a] - c[a]) / h[a], -1.0f, 1.0f) * 32767.0f;
      put(out, pos_offset + 6 * k + 2 * a, static_cast<std::int16_t>(std::lround(q)));
    }
    const std::array<std::uint8_t, 3> rgb =
        has_colors ? cloud.colors[i] : std::array<std::uint8_t, 3>{255, 255, 255};
    std::memcpy(out.data() + color_offset + 3 * k, rgb.data(), 3);
  }
  return out;
}

PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total,
                               std::vector<MapGroup>* groups) {
  if (payload.size() < kMapHeaderBytes || std::memcmp(payload.data(), kMapMagic, 8) != 0)
    throw InputError("map payload: no MFMAP02 header");
  const std::size_t n = get<std::uint32_t>(payload, 8);
  const std::size_t m = get<std::uint32_t>(payload, 40);
  const std::size_t expected = kMapHeaderBytes + m + 9 * n;
  if (m % 4 != 0 || payload.size() != expected)
    throw InputError("map payload: " + std::to_string(payload.size()) + " bytes for " +
                     std::to_string(n) + " points and a " + std::to_string(m) +
                     "-byte index, expected " + std::to_string(expected) +
                     " (and an index of a multiple of 4 bytes)");
  std::vector<MapGroup> index;
  try {
    const nlohmann::json j = nlohmann::json::parse(payload.substr(kMapHeaderBytes, m));
    std::size_t sum = 0;
    for (const auto& g : j.at("groups")) {
      index.push_back({g.at("robot").get<std::string>(), g.at("count").get<std::size_t>()});
      sum += index.back().count;
    }
    if (sum != n)
      throw InputError("groups hold " + std::to_string(sum) + " points, not " + std::to_string(n));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("map payload: bad index: ") + e.what());
  } catch (const InputError& e) {
    throw InputError(std::string("map payload: bad index: ") + e.what());
  }
  if (total) *total = get<std::uint32_t>(payload, 12);
  if (groups) *groups = index;
  Eigen::Vector3f lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = get<float>(payload, 16 + 4 * a);
    hi[a] = get<float>(payload, 28 + 4 * a);
  }
  const Eigen::Vector3f c = 0.5f * (lo + hi), h = 0.5f * (hi - lo);
  PointCloudRGB cloud;
  cloud.reserve(n);
  const std::size_t pos_offset = kMapHeaderBytes + m;
  const std::size_t color_offset = pos_offset + 6 * n;
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Vector3f p;
    for (int a = 0; a < 3; ++a)
      p[a] = c[a] + h[a] * get<std::int16_t>(payload, pos_offset + 6 * k + 2 * a) / 32767.0f;
    cloud.points.push_back(p);
    std::array<std::uint8_t, 3> rgb;
    std::memcpy(rgb.data(), payload.data() + color_offset + 3 * k, 3);
    cloud.colors.push_back(rgb);
  }
  return cloud;
}

}  // namespace mapfuse::web
