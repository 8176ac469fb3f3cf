#include "mapfuse/sim/sensor_noise.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace mapfuse::sim {
namespace {

// The sensor model runs on every pixel of every frame (300 k depth and 900 k colour values), so
// it avoids per-value transcendental calls: normal samples come from an inverse-CDF table
// indexed by 16 random bits, dropout decisions compare raw random bits with integer thresholds,
// and the blur is fixed-point. Everything stays deterministic for a generator seed.

constexpr int kNormalBits = 16;
constexpr std::size_t kNormalSize = std::size_t{1} << kNormalBits;

/// Inverse of the standard normal CDF (Acklam's rational approximation, relative error 1e-9).
double inverseNormalCdf(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - lo) return -inverseNormalCdf(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

/// Standard normal samples at the centres of 2^16 equal-probability bins (|x| <= 4.3).
const std::vector<float>& normalTable() {
  static const std::vector<float> table = [] {
    std::vector<float> t(kNormalSize);
    for (std::size_t i = 0; i < kNormalSize; ++i)
      t[i] = static_cast<float>(inverseNormalCdf((i + 0.5) / kNormalSize));
    return t;
  }();
  return table;
}

/// Probability p as a threshold on 32 random bits: P(bits < threshold) = p.
std::uint64_t threshold32(double p) {
  return static_cast<std::uint64_t>(std::clamp(p, 0.0, 1.0) * 4294967296.0);
}

std::vector<int> fixedPointKernel(double sigma, int one) {
  const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
  std::vector<double> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  std::vector<int> out(k.size());
  int total = 0;
  for (std::size_t i = 0; i < k.size(); ++i)
    total += out[i] = static_cast<int>(std::lround(k[i] / sum * one));
  out[r] += one - total;  // weights sum to exactly `one`
  return out;
}

/// Separable fixed-point Gaussian (weights sum to 2^12), rows then columns, clamped borders;
/// the row pass keeps 8 fractional bits in 16-bit values. Adds noise[i] (when given; `draw`
/// refills it before each output row) before the final rounding and clamping. R > 0 fixes the
/// radius at compile time; R == 0 takes it from `radius`.
template <int R, class Draw>
void blurFixed(ColorImage& color, const int* kernel, const int* noise, const Draw& draw,
               NoiseScratch& scratch, int radius = R) {
  const int w = color.width(), h = color.height(), stride = w * 3;
  const int r = R > 0 ? R : radius, taps = 2 * r + 1;
  const std::vector<std::uint32_t> k(kernel, kernel + taps);
  std::vector<std::uint16_t>& line = scratch.line;
  line.resize(static_cast<std::size_t>(w + 2 * r) * 3);
  std::vector<std::uint16_t>& tmp = scratch.blurred;
  tmp.resize(static_cast<std::size_t>(w) * h * 3);
  for (int v = 0; v < h; ++v) {
    const std::uint8_t* src = color.row(v);
    for (int u = -r; u < w + r; ++u)
      for (int c = 0; c < 3; ++c) line[(u + r) * 3 + c] = src[std::clamp(u, 0, w - 1) * 3 + c];
    const std::uint16_t* __restrict in = line.data();
    std::uint16_t* __restrict out = tmp.data() + static_cast<std::size_t>(v) * stride;
    for (int i = 0; i < stride; ++i) {
      std::uint32_t s = 0;
      for (int j = 0; j < (R > 0 ? 2 * R + 1 : taps); ++j) s += k[j] * in[i + j * 3];
      out[i] = static_cast<std::uint16_t>((s + 8) >> 4);
    }
  }
  std::vector<std::uint32_t>& acc = scratch.acc;
  acc.resize(static_cast<std::size_t>(stride));
  for (int v = 0; v < h; ++v) {
    std::uint32_t* __restrict a = acc.data();
    std::fill(acc.begin(), acc.end(), 1u << 19);
    for (int j = 0; j < taps; ++j) {
      const std::uint16_t* __restrict row =
          tmp.data() + static_cast<std::size_t>(std::clamp(v + j - r, 0, h - 1)) * stride;
      const std::uint32_t kj = k[j];
      for (int i = 0; i < stride; ++i) a[i] += kj * row[i];
    }
    draw();
    std::uint8_t* __restrict dst = color.row(v);
    if (noise) {
      for (int i = 0; i < stride; ++i)
        dst[i] =
            static_cast<std::uint8_t>(std::clamp(static_cast<int>(a[i] >> 20) + noise[i], 0, 255));
    } else {
      for (int i = 0; i < stride; ++i)
        dst[i] = static_cast<std::uint8_t>(std::min(a[i] >> 20, 255u));
    }
  }
}

}  // namespace

void applyDepthRange(DepthImage& depth, double min_m, double max_m) {
  float* p = depth.data();
  const float lo = static_cast<float>(min_m), hi = static_cast<float>(max_m);
  for (std::size_t i = 0; i < depth.pixelCount(); ++i)
    if (!(p[i] >= lo && p[i] <= hi)) p[i] = 0.0f;
}

void applyDepthNoise(DepthImage& depth, const Intrinsics& K, const NoiseParams& p, NoiseRng& rng) {
  NoiseScratch scratch;
  applyDepthNoise(depth, K, p, rng, scratch);
}

void applyDepthNoise(DepthImage& depth, const Intrinsics& K, const NoiseParams& p, NoiseRng& rng,
                     NoiseScratch& scratch) {
  if (!p.enabled) return;
  const int W = depth.width(), H = depth.height();
  // Decisions are taken on the exact image.
  if (scratch.exact.width() != W || scratch.exact.height() != H) scratch.exact = DepthImage(W, H);
  std::copy(depth.data(), depth.data() + depth.pixelCount(), scratch.exact.data());
  const DepthImage& exact = scratch.exact;
  const float* normal = normalTable().data();
  const double grazing = p.grazing_angle_deg * M_PI / 180.0;
  const float cos2_grazing = static_cast<float>(std::cos(grazing) * std::cos(grazing));
  const std::uint64_t random_thr = threshold32(p.random_dropout);
  const std::uint64_t edge_thr = threshold32(p.edge_dropout) >> 16;  // on 16 bits
  const float jump = static_cast<float>(p.edge_jump_m);
  const float ifx = static_cast<float>(1.0 / K.fx), ify = static_cast<float>(1.0 / K.fy);
  const float cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const double bf = p.baseline_focal_px_m, step = p.disparity_step_px;
  const double bf_step = step > 0 ? bf / step : 0.0;
  for (int v = 0; v < H; ++v) {
    const float* e = exact.row(v);
    const float* up = v > 0 ? exact.row(v - 1) : nullptr;
    const float* down = v + 1 < H ? exact.row(v + 1) : nullptr;
    float* out = depth.row(v);
    const float yn = (v - cy) * ify;
    for (int u = 0; u < W; ++u) {
      const float z = e[u];
      if (!(z > 0)) continue;
      const std::uint64_t r = rng.next();
      if ((r & 0xFFFFFFFFull) < random_thr) {
        out[u] = 0;
        continue;
      }
      // Depth edge: a 4-neighbour inside the image that is missing or jumps by more than jump * z.
      const float zl = u > 0 ? e[u - 1] : z, zr = u + 1 < W ? e[u + 1] : z;
      const float zu = up ? up[u] : z, zd = down ? down[u] : z;
      const float lim = jump * z;
      const bool edge = !(zl > 0) || !(zr > 0) || !(zu > 0) || !(zd > 0) ||
                        std::abs(zl - z) > lim || std::abs(zr - z) > lim ||
                        std::abs(zu - z) > lim || std::abs(zd - z) > lim;
      if (edge && (r >> 48) < edge_thr) {
        out[u] = 0;
        continue;
      }
      // Angle of incidence from central differences of the back-projected neighbours.
      if (u > 0 && v > 0 && u + 1 < W && v + 1 < H && zl > 0 && zr > 0 && zu > 0 && zd > 0) {
        const float xl = (u - 1 - cx) * ifx, xr = (u + 1 - cx) * ifx, xc = (u - cx) * ifx;
        const float yu = (v - 1 - cy) * ify, yd = (v + 1 - cy) * ify;
        const float dx0 = xr * zr - xl * zl, dx1 = yn * (zr - zl), dx2 = zr - zl;
        const float dy0 = xc * (zd - zu), dy1 = yd * zd - yu * zu, dy2 = zd - zu;
        const float n0 = dx1 * dy2 - dx2 * dy1, n1 = dx2 * dy0 - dx0 * dy2,
                    n2 = dx0 * dy1 - dx1 * dy0;
        const float dot = n0 * xc + n1 * yn + n2;
        const float nn = n0 * n0 + n1 * n1 + n2 * n2, rr = xc * xc + yn * yn + 1.0f;
        // c2 < cos2_grazing  <=>  dot^2 < cos2_grazing * nn * rr (no division)
        if (dot * dot < cos2_grazing * nn * rr) {
          const double c2 = nn > 0 ? double(dot) * dot / (double(nn) * rr) : 0.0;
          const double angle = std::acos(std::sqrt(c2));
          // Certain loss at 90 degrees, rising linearly from the threshold.
          const double drop = (angle - grazing) / (0.5 * M_PI - grazing + 1e-9);
          if (rng.uniform() < drop) {
            out[u] = 0;
            continue;
          }
        }
      }
      double noisy = z + p.axial_coeff * double(z) * z * normal[(r >> 32) & 0xFFFF];
      if (step > 0 && noisy > 0) {
        const double k = std::nearbyint(bf_step / noisy);  // disparity in quantisation steps
        noisy = k > 0 ? bf / (k * step) : 0.0;
      }
      out[u] = noisy > 0 ? static_cast<float>(noisy) : 0.0f;
    }
  }
}

void applyColorNoise(ColorImage& color, const NoiseParams& p, NoiseRng& rng) {
  NoiseScratch scratch;
  applyColorNoise(color, p, rng, scratch);
}

void applyColorNoise(ColorImage& color, const NoiseParams& p, NoiseRng& rng,
                     NoiseScratch& scratch) {
  if (!p.enabled) return;
  const int w = color.width(), h = color.height();
  const int stride = w * 3;
  // Additive noise: round(x + sigma n) = x + round(sigma n) for integer x, so a table of rounded
  // offsets indexed by 16 random bits gives the same distribution.
  std::vector<std::int16_t>& offsets = scratch.offsets;
  if (p.color_sigma <= 0) {
    offsets.clear();
  } else if (scratch.offsets_sigma != p.color_sigma || offsets.size() != kNormalSize) {
    const float* normal = normalTable().data();
    offsets.resize(kNormalSize);
    for (std::size_t i = 0; i < kNormalSize; ++i)
      offsets[i] = static_cast<std::int16_t>(std::lround(p.color_sigma * normal[i]));
  }
  scratch.offsets_sigma = offsets.empty() ? -1.0 : p.color_sigma;
  std::vector<int>& noise_row = scratch.noise_row;
  noise_row.resize(offsets.empty() ? 0 : static_cast<std::size_t>(stride));
  auto drawRow = [&] {
    for (int i = 0; i < stride; i += 4) {
      const std::uint64_t r = rng.next();
      for (int k = 0; k < 4 && i + k < stride; ++k)
        noise_row[static_cast<std::size_t>(i + k)] = offsets[(r >> (16 * k)) & 0xFFFF];
    }
  };
  if (p.blur_sigma_px > 0) {
    const std::vector<int> k = fixedPointKernel(p.blur_sigma_px, 1 << 12);
    const int* noise = offsets.empty() ? nullptr : noise_row.data();
    const auto draw = [&] {
      if (noise) drawRow();
    };
    switch (k.size()) {  // fixed tap counts let the compiler vectorise the passes
      case 3:
        blurFixed<1>(color, k.data(), noise, draw, scratch);
        break;
      case 5:
        blurFixed<2>(color, k.data(), noise, draw, scratch);
        break;
      case 7:
        blurFixed<3>(color, k.data(), noise, draw, scratch);
        break;
      case 9:
        blurFixed<4>(color, k.data(), noise, draw, scratch);
        break;
      default:
        blurFixed<0>(color, k.data(), noise, draw, scratch, static_cast<int>(k.size() / 2));
        break;
    }
  } else if (!offsets.empty()) {
    for (int v = 0; v < h; ++v) {
      std::uint8_t* dst = color.row(v);
      drawRow();
      for (int i = 0; i < stride; ++i)
        dst[i] = static_cast<std::uint8_t>(
            std::clamp(dst[i] + noise_row[static_cast<std::size_t>(i)], 0, 255));
    }
  }
}

}  // namespace mapfuse::sim
