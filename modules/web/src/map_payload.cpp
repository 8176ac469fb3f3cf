#include "mapfuse/web/map_payload.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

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

std::string encodeMapPayload(const PointCloudRGB& cloud, std::size_t budget) {
  const std::size_t total = cloud.size();
  const std::size_t n = downsampledCount(total, budget);
  // Index k of the payload is point floor(k * total / n): evenly spread, deterministic.
  const auto source = [&](std::size_t k) {
    return static_cast<std::size_t>((static_cast<unsigned __int128>(k) * total) / n);
  };
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  bool first = true;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3f& p = cloud.points[source(k)];
    if (!p.allFinite()) continue;
    lo = first ? p : lo.cwiseMin(p);
    hi = first ? p : hi.cwiseMax(p);
    first = false;
  }
  std::string out(kMapHeaderBytes + 9 * n, '\0');
  std::memcpy(out.data(), kMapMagic, sizeof(kMapMagic));
  put(out, 8, static_cast<std::uint32_t>(n));
  put(out, 12, static_cast<std::uint32_t>(std::min<std::size_t>(total, UINT32_MAX)));
  for (int a = 0; a < 3; ++a) {
    put(out, 16 + 4 * a, lo[a]);
    put(out, 28 + 4 * a, hi[a]);
  }
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  const Eigen::Vector3f h = (0.5f * (hi - lo)).cwiseMax(1e-9f);
  const bool has_colors = cloud.colors.size() == cloud.points.size();
  const std::size_t color_offset = kMapHeaderBytes + 6 * n;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = source(k);
    Eigen::Vector3f p = cloud.points[i];
    if (!p.allFinite()) p = c;  // a NaN point is drawn at the centre rather than breaking the box
    for (int a = 0; a < 3; ++a) {
      const float q = std::clamp((p[a] - c[a]) / h[a], -1.0f, 1.0f) * 32767.0f;
      put(out, kMapHeaderBytes + 6 * k + 2 * a, static_cast<std::int16_t>(std::lround(q)));
    }
    const std::array<std::uint8_t, 3> rgb =
        has_colors ? cloud.colors[i] : std::array<std::uint8_t, 3>{255, 255, 255};
    std::memcpy(out.data() + color_offset + 3 * k, rgb.data(), 3);
  }
  return out;
}

PointCloudRGB decodeMapPayload(const std::string& payload, std::size_t* total) {
  if (payload.size() < kMapHeaderBytes || std::memcmp(payload.data(), kMapMagic, 8) != 0)
    throw InputError("map payload: no MFMAP01 header");
  const std::size_t n = get<std::uint32_t>(payload, 8);
  if (payload.size() != kMapHeaderBytes + 9 * n)
    throw InputError("map payload: " + std::to_string(payload.size()) + " bytes for " +
                     std::to_string(n) + " points, expected " +
                     std::to_string(kMapHeaderBytes + 9 * n));
  if (total) *total = get<std::uint32_t>(payload, 12);
  Eigen::Vector3f lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = get<float>(payload, 16 + 4 * a);
    hi[a] = get<float>(payload, 28 + 4 * a);
  }
  const Eigen::Vector3f c = 0.5f * (lo + hi), h = 0.5f * (hi - lo);
  PointCloudRGB cloud;
  cloud.reserve(n);
  const std::size_t color_offset = kMapHeaderBytes + 6 * n;
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Vector3f p;
    for (int a = 0; a < 3; ++a)
      p[a] = c[a] + h[a] * get<std::int16_t>(payload, kMapHeaderBytes + 6 * k + 2 * a) / 32767.0f;
    cloud.points.push_back(p);
    std::array<std::uint8_t, 3> rgb;
    std::memcpy(rgb.data(), payload.data() + color_offset + 3 * k, 3);
    cloud.colors.push_back(rgb);
  }
  return cloud;
}

}  // namespace mapfuse::web
