#pragma once
// Kinect-v1-like sensor model applied to exact rendered images (DESIGN §1.1 simulator):
//   depth: dropouts at depth edges and grazing angles (angle of incidence above
//          grazing_angle_deg), random dropouts, axial Gaussian noise sigma = axial_coeff * z^2
//          (Khoshelham & Elberink 2012 give ~1.4e-3 z^2 for Kinect v1), then disparity
//          quantisation z = bf / (round(bf / z / step) * step);
//   colour: Gaussian blur and additive Gaussian noise.
// Range limits are separate (applyDepthRange) because they hold with noise off too.
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

/// A small fast generator (splitmix64) for per-pixel noise; deterministic for a seed.
class NoiseRng {
 public:
  explicit NoiseRng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  /// Approximately standard normal (sum of four uniform 16-bit parts, Irwin-Hall, rescaled).
  double normal() {
    const std::uint64_t r = next();
    const double s = static_cast<double>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) +
                                         ((r >> 32) & 0xFFFF) + (r >> 48)) /
                     65536.0;
    return (s - 2.0) * 1.7320508075688772;  // variance of the sum is 4/12
  }

 private:
  std::uint64_t state_;
};

/// Buffers of the sensor model kept from frame to frame (a frame's worth of fresh memory costs a
/// page fault every 4 KiB). One per thread; the results do not depend on it.
struct NoiseScratch {
  DepthImage exact;                    ///< the depth before noise
  std::vector<std::uint16_t> blurred;  ///< colour after the row pass
  std::vector<std::uint16_t> line;
  std::vector<std::uint32_t> acc;
  std::vector<int> noise_row;
  std::vector<std::int16_t> offsets;  ///< rounded colour noise offsets for offsets_sigma
  double offsets_sigma = -1.0;
};

/// Sets depths outside [min_m, max_m] to 0 (no measurement).
void applyDepthRange(DepthImage& depth, double min_m, double max_m);

/// Applies the depth part of the sensor model in place (no-op when !p.enabled).
void applyDepthNoise(DepthImage& depth, const Intrinsics& K, const NoiseParams& p, NoiseRng& rng);
void applyDepthNoise(DepthImage& depth, const Intrinsics& K, const NoiseParams& p, NoiseRng& rng,
                     NoiseScratch& scratch);

/// Applies blur and colour noise in place (no-op when !p.enabled).
void applyColorNoise(ColorImage& color, const NoiseParams& p, NoiseRng& rng);
void applyColorNoise(ColorImage& color, const NoiseParams& p, NoiseRng& rng, NoiseScratch& scratch);

}  // namespace mapfuse::sim
