#include "mapfuse/sim/texture.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#ifdef MAPFUSE_SIM_HAVE_APRILTAG
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#endif

#include "mapfuse/core/error.hpp"

namespace mapfuse::sim {
namespace {

using Rgb = std::array<double, 3>;

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Tileable value noise on a lattice of `period` cells per texture side, in [0, 1]. Lattice
/// values are hashed once per period and cached.
class ValueNoise {
 public:
  explicit ValueNoise(std::uint64_t seed) : seed_(seed) {}
  double at(double u, double v, int period) const {
    const std::vector<double>& lattice = latticeOf(period);
    const double x = u * period, y = v * period;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = smooth(x - x0), fy = smooth(y - y0);
    auto h = [&](int i, int j) {
      i = ((i % period) + period) % period;
      j = ((j % period) + period) % period;
      return lattice[static_cast<std::size_t>(j) * period + i];
    };
    const double a = h(x0, y0), b = h(x0 + 1, y0), c = h(x0, y0 + 1), d = h(x0 + 1, y0 + 1);
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
  }
  /// Fractal sum of octaves starting at `period`, in [0, 1].
  double fbm(double u, double v, int period, int octaves = 4) const {
    double sum = 0, amp = 1, norm = 0;
    for (int o = 0; o < octaves; ++o, period *= 2, amp *= 0.5) {
      sum += amp * at(u, v, period);
      norm += amp;
    }
    return sum / norm;
  }

 private:
  static double smooth(double t) { return t * t * (3 - 2 * t); }
  const std::vector<double>& latticeOf(int period) const {
    auto it = cache_.find(period);
    if (it != cache_.end()) return it->second;
    std::vector<double> values(static_cast<std::size_t>(period) * period);
    for (std::size_t k = 0; k < values.size(); ++k)
      values[k] = static_cast<double>(splitmix(seed_ ^ (static_cast<std::uint64_t>(period) << 40) ^
                                               (k * 0x9E3779B97F4A7C15ull)) >>
                                      11) /
                  9007199254740992.0;
    return cache_.emplace(period, std::move(values)).first->second;
  }
  std::uint64_t seed_;
  mutable std::map<int, std::vector<double>> cache_;
};

std::uint8_t toByte(double x) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(x * 255.0), 0L, 255L));
}

void put(ColorImage& img, int u, int v, const Rgb& c) {
  for (int k = 0; k < 3; ++k) img.at(u, v, k) = toByte(c[k]);
}

Rgb scale(const Rgb& c, double s) {
  return {c[0] * s, c[1] * s, c[2] * s};
}
Rgb mix(const Rgb& a, const Rgb& b, double t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}

template <class F>
ColorImage fill(int size, F&& colorAt) {
  ColorImage img(size, size);
  for (int v = 0; v < size; ++v)
    for (int u = 0; u < size; ++u) put(img, u, v, colorAt((u + 0.5) / size, (v + 0.5) / size));
  return img;
}

ColorImage plain(const ValueNoise& n, const Rgb& tint, int size) {
  return fill(size, [&](double u, double v) {
    return scale(tint, 0.88 + 0.12 * n.fbm(u, v, 4, 6) + 0.05 * (n.at(u, v, 128) - 0.5));
  });
}

ColorImage concrete(const ValueNoise& n, const Rgb& tint, int size) {
  return fill(size, [&](double u, double v) {
    double s = 0.72 + 0.3 * n.fbm(u, v, 8, 6);
    const double speck = n.at(u, v, 256);
    if (speck > 0.93) s *= 0.6;  // pores
    if (speck < 0.05) s *= 1.15;
    return scale(tint, s);
  });
}

ColorImage wood(const ValueNoise& n, const Rgb& tint, int size, std::mt19937_64& rng) {
  // Six planks along v per repetition, each with its own shade and grain phase.
  constexpr int kPlanks = 6;
  std::uniform_real_distribution<double> shade(0.75, 1.1), phase(0, 100);
  std::array<double, kPlanks> plank_shade{}, plank_phase{}, plank_offset{};
  for (int i = 0; i < kPlanks; ++i) {
    plank_shade[i] = shade(rng);
    plank_phase[i] = phase(rng);
    plank_offset[i] = phase(rng) / 100.0;
  }
  return fill(size, [&](double u, double v) {
    const int p = std::min(kPlanks - 1, static_cast<int>(v * kPlanks));
    const double within = v * kPlanks - p;
    const double along = u + plank_offset[p];
    const double grain =
        0.5 + 0.5 * std::sin(plank_phase[p] + 60.0 * within + 9.0 * n.fbm(along, v, 4, 4));
    double s = plank_shade[p] * (0.78 + 0.22 * grain) * (0.9 + 0.2 * n.at(along, v, 64));
    if (within < 0.025 || within > 0.975) s *= 0.45;  // seam between planks
    // Butt joints: one per plank per repetition, at its own offset.
    const double joint = std::fmod(along + 1.0, 1.0);
    if (joint < 0.006) s *= 0.5;
    return scale(tint, s);
  });
}

ColorImage tiles(const ValueNoise& n, const Rgb& tint, int size, std::mt19937_64& rng) {
  constexpr int kTiles = 4;
  std::uniform_real_distribution<double> shade(0.8, 1.15);
  std::array<double, kTiles * kTiles> tile_shade{};
  for (auto& s : tile_shade) s = shade(rng);
  const Rgb grout{0.35, 0.35, 0.33};
  return fill(size, [&](double u, double v) {
    const double x = u * kTiles, y = v * kTiles;
    const int i = std::min(kTiles - 1, static_cast<int>(x)),
              j = std::min(kTiles - 1, static_cast<int>(y));
    const double fx = x - i, fy = y - j;
    if (fx < 0.04 || fy < 0.04) return grout;
    const double marble = 0.85 + 0.25 * n.fbm(u, v, 8, 5);
    return scale(tint, tile_shade[j * kTiles + i] * marble);
  });
}

ColorImage carpet(const ValueNoise& n, const Rgb& tint, int size) {
  return fill(size, [&](double u, double v) {
    // Diamond pattern plus fibres.
    const double d = std::abs(std::fmod(u * 8 + v * 8, 2.0) - 1.0) +
                     std::abs(std::fmod(u * 8 - v * 8 + 16, 2.0) - 1.0);
    const double pattern = d < 0.6 ? 0.75 : 1.0;
    const double fibre = 0.8 + 0.4 * n.at(u, v, 256);
    return scale(tint, pattern * fibre * (0.85 + 0.2 * n.fbm(u, v, 4, 3)));
  });
}

ColorImage brick(const ValueNoise& n, const Rgb& tint, int size, std::mt19937_64& rng) {
  constexpr int kRows = 8, kCols = 4;
  std::uniform_real_distribution<double> shade(0.75, 1.15);
  std::array<double, kRows * kCols> brick_shade{};
  for (auto& s : brick_shade) s = shade(rng);
  const Rgb mortar{0.75, 0.73, 0.68};
  return fill(size, [&](double u, double v) {
    const double y = v * kRows;
    const int r = std::min(kRows - 1, static_cast<int>(y));
    const double x = u * kCols + (r % 2 ? 0.5 : 0.0);
    const int c = static_cast<int>(std::floor(x)) % kCols;
    const double fx = x - std::floor(x), fy = y - r;
    if (fy < 0.08 || fx < 0.04) return scale(mortar, 0.9 + 0.2 * n.at(u, v, 128));
    return scale(tint, brick_shade[r * kCols + c] * (0.8 + 0.3 * n.fbm(u, v, 16, 4)));
  });
}

Rgb randomColor(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> c(0.0, 1.0);
  return {c(rng), c(rng), c(rng)};
}

/// A poster: a coloured background with random rectangles, discs, triangles, bars and rows of
/// "text" blocks, inside a white margin.
ColorImage poster(const ValueNoise& n, int size, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Rgb bg = mix(randomColor(rng), {1, 1, 1}, 0.4);
  ColorImage img =
      fill(size, [&](double u, double v) { return scale(bg, 0.85 + 0.25 * n.fbm(u, v, 4, 3)); });
  // Paints the pixels inside a shape, searching the box [x0, x1] x [y0, y1] (texture units).
  auto paintIn = [&](double x0, double y0, double x1, double y1, auto&& inside, const Rgb& c) {
    const int u0 = std::max(0, static_cast<int>(x0 * size)),
              u1 = std::min(size, static_cast<int>(x1 * size) + 1);
    const int v0 = std::max(0, static_cast<int>(y0 * size)),
              v1 = std::min(size, static_cast<int>(y1 * size) + 1);
    for (int v = v0; v < v1; ++v)
      for (int u = u0; u < u1; ++u)
        if (inside((u + 0.5) / size, (v + 0.5) / size)) put(img, u, v, c);
  };
  auto paint = [&](auto&& inside, const Rgb& c) { paintIn(0, 0, 1, 1, inside, c); };
  const int shapes = 18 + static_cast<int>(uni(rng) * 14);
  for (int s = 0; s < shapes; ++s) {
    const Rgb c = randomColor(rng);
    const double cx = uni(rng), cy = uni(rng), r = 0.03 + 0.12 * uni(rng);
    const double r2 = r * (0.3 + 0.7 * uni(rng)), ang = uni(rng) * M_PI;
    switch (static_cast<int>(uni(rng) * 4)) {
      case 0:  // rotated rectangle
        paintIn(
            cx - 2.6 * r, cy - 2.6 * r, cx + 2.6 * r, cy + 2.6 * r,
            [&](double u, double v) {
              const double du = u - cx, dv = v - cy;
              const double a = du * std::cos(ang) + dv * std::sin(ang);
              const double b = -du * std::sin(ang) + dv * std::cos(ang);
              return std::abs(a) < r && std::abs(b) < r2;
            },
            c);
        break;
      case 1:  // disc or ring
        paintIn(
            cx - 2.6 * r, cy - 2.6 * r, cx + 2.6 * r, cy + 2.6 * r,
            [&](double u, double v) {
              const double d = std::hypot(u - cx, v - cy);
              return d < r && (r2 > 0.6 * r || d > 0.5 * r);
            },
            c);
        break;
      case 2:  // triangle
        paintIn(
            cx - 2.6 * r, cy - 2.6 * r, cx + 2.6 * r, cy + 2.6 * r,
            [&](double u, double v) {
              const double du = (u - cx) / r, dv = (v - cy) / r;
              return dv < 0.5 && dv > -1.0 + 2.0 * std::abs(du);
            },
            c);
        break;
      default:  // bar
        paintIn(
            cx - 2.6 * r, cy - 2.6 * r, cx + 2.6 * r, cy + 2.6 * r,
            [&](double u, double v) {
              const double du = u - cx, dv = v - cy;
              const double a = du * std::cos(ang) + dv * std::sin(ang);
              const double b = -du * std::sin(ang) + dv * std::cos(ang);
              return std::abs(a) < 2.5 * r && std::abs(b) < 0.012;
            },
            c);
    }
  }
  // Rows of "words": dark blocks of random length.
  const double text_top = 0.72 + 0.1 * uni(rng);
  for (double y = text_top; y < 0.92; y += 0.04) {
    for (double x = 0.08; x < 0.9;) {
      const double w = 0.02 + 0.08 * uni(rng);
      const double x0 = x, y0 = y;
      paintIn(x0, y0, x0 + w, y0 + 0.022,
              [&](double u, double v) { return u > x0 && u < x0 + w && v > y0 && v < y0 + 0.022; },
              {0.08, 0.08, 0.1});
      x += w + 0.02;
    }
  }
  paint([](double u, double v) { return u < 0.03 || u > 0.97 || v < 0.03 || v > 0.97; },
        {0.97, 0.97, 0.95});
  return img;
}

}  // namespace

ColorImage generateTagTexture(int tag_id, int size) {
#ifdef MAPFUSE_SIM_HAVE_APRILTAG
  apriltag_family_t* family = tag36h11_create();
  if (tag_id < 0 || static_cast<std::uint32_t>(tag_id) >= family->ncodes) {
    const std::uint32_t n = family->ncodes;
    tag36h11_destroy(family);
    throw InputError("tag: robot id " + std::to_string(tag_id) + " has no tag36h11 tag (0.." +
                     std::to_string(n - 1) + ")");
  }
  image_u8_t* tag = apriltag_to_image(family, tag_id);
  ColorImage img(size, size);
  for (int v = 0; v < size; ++v)
    for (int u = 0; u < size; ++u) {
      const std::uint8_t g =
          tag->buf[(v * tag->height / size) * tag->stride + u * tag->width / size];
      for (int c = 0; c < 3; ++c) img.row(v)[3 * u + c] = g;
    }
  image_u8_destroy(tag);
  tag36h11_destroy(family);
  return img;
#else
  (void)size;
  throw UnavailableError("tag: robot " + std::to_string(tag_id) +
                         " wears an AprilTag, but this build has no libapriltag");
#endif
}

std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return splitmix(splitmix(splitmix(seed) ^ a) ^ (b * 0x9E3779B97F4A7C15ull));
}

double textureRepeatMetres(TextureKind kind) {
  switch (kind) {
    case TextureKind::kPlain:
      return 2.5;
    case TextureKind::kWood:
      return 1.6;
    case TextureKind::kTiles:
      return 1.2;
    case TextureKind::kCarpet:
      return 1.0;
    case TextureKind::kBrick:
      return 1.2;
    case TextureKind::kConcrete:
      return 1.5;
    case TextureKind::kPoster:
      return 0.0;
  }
  return 1.0;
}

ColorImage generateTexture(TextureKind kind, std::uint64_t seed, const std::array<double, 3>& tint,
                           int size) {
  std::mt19937_64 rng(mixSeed(seed, static_cast<std::uint64_t>(kind) + 1));
  const ValueNoise noise(mixSeed(seed, 0x5eed, static_cast<std::uint64_t>(kind)));
  switch (kind) {
    case TextureKind::kPlain:
      return plain(noise, tint, size);
    case TextureKind::kWood:
      return wood(noise, tint, size, rng);
    case TextureKind::kTiles:
      return tiles(noise, tint, size, rng);
    case TextureKind::kCarpet:
      return carpet(noise, tint, size);
    case TextureKind::kBrick:
      return brick(noise, tint, size, rng);
    case TextureKind::kConcrete:
      return concrete(noise, tint, size);
    case TextureKind::kPoster:
      return poster(noise, size, rng);
  }
  return plain(noise, tint, size);
}

}  // namespace mapfuse::sim
