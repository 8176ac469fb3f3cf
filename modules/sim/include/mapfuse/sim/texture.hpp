#pragma once
// Procedural textures, generated deterministically from a seed: wood planks, tiles, carpet,
// bricks, concrete, plain paint and posters of random shapes. Each has structure at several
// scales (fractal value noise plus edges) so that ORB/SIFT find corners at any viewing distance.
#include <array>
#include <cstdint>

#include "mapfuse/core/image.hpp"
#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

/// Mixes a seed with further values (splitmix64), for per-surface and per-frame seeds.
std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0);

/// A size x size texture of `kind`, tinted with `tint` (RGB in [0, 1]; posters ignore it).
ColorImage generateTexture(TextureKind kind, std::uint64_t seed, const std::array<double, 3>& tint,
                           int size = 512);

/// The tag36h11 image of `tag_id` (10x10 cells with its white border) scaled to size x size
/// with sharp cell edges. Throws UnavailableError when built without libapriltag, InputError
/// for an id the family does not have.
ColorImage generateTagTexture(int tag_id, int size = 500);

/// Metres covered by one repetition of a texture of this kind on a surface (posters: 0, they are
/// stretched once over their quad).
double textureRepeatMetres(TextureKind kind);

}  // namespace mapfuse::sim
