// Mipmapped RGB textures with wrap-around addressing, and the procedural texture generators.
#ifndef DEEPTAM_HOST_SYNTHETIC_TEXTURE_H_
#define DEEPTAM_HOST_SYNTHETIC_TEXTURE_H_

#include <cmath>
#include <cstdint>

#include "host/synthetic/heap_array.h"

namespace deeptam {
namespace synthetic {

/// One mip level: w x h texels (powers of two), RGBA8 packed little-endian (R in the low byte).
struct MipLevel {
  int w = 0, h = 0;
  uint32_t mask_w = 0, mask_h = 0;
  const uint32_t* texels = nullptr;
};

/// RGB colour, float, 0..255.
struct Rgb {
  float r = 0, g = 0, b = 0;
};

/// A tileable texture with a full mip chain down to 1x1 (box-filtered). Built at setup; sampling
/// is read-only and thread-safe.
class Texture {
 public:
  static constexpr int kMaxLevels = 16;

  /// Builds from w x h RGB8 pixels (w, h powers of two, <= 4096); generates the mip chain.
  /// Returns false on a bad size.
  bool build(const uint8_t* rgb, int w, int h);

  int levels() const { return levels_; }
  int width() const { return level_[0].w; }
  int height() const { return level_[0].h; }
  const MipLevel& level(int i) const { return level_[i]; }

  /// Bilinear sample of level `lv` at texel coordinates (u, v) of level 0 (texel centres at
  /// half-integers), wrapped.
  Rgb bilinear(float u, float v, int lv) const {
    const MipLevel& m = level_[lv];
    const float scale = kInvPow2[lv];
    const float s = u * scale - 0.5f;
    const float t = v * scale - 0.5f;
    const float fs = std::floor(s);
    const float ft = std::floor(t);
    const float ax = s - fs;
    const float ay = t - ft;
    const uint32_t x0 = static_cast<uint32_t>(static_cast<int32_t>(fs)) & m.mask_w;
    const uint32_t y0 = static_cast<uint32_t>(static_cast<int32_t>(ft)) & m.mask_h;
    const uint32_t x1 = (x0 + 1u) & m.mask_w;
    const uint32_t y1 = (y0 + 1u) & m.mask_h;
    const uint32_t* r0 = m.texels + static_cast<size_t>(y0) * static_cast<uint32_t>(m.w);
    const uint32_t* r1 = m.texels + static_cast<size_t>(y1) * static_cast<uint32_t>(m.w);
    const uint32_t p00 = r0[x0], p01 = r0[x1], p10 = r1[x0], p11 = r1[x1];
    const float w00 = (1.0f - ax) * (1.0f - ay), w01 = ax * (1.0f - ay);
    const float w10 = (1.0f - ax) * ay, w11 = ax * ay;
    Rgb c;
    c.r = w00 * ch(p00, 0) + w01 * ch(p01, 0) + w10 * ch(p10, 0) + w11 * ch(p11, 0);
    c.g = w00 * ch(p00, 8) + w01 * ch(p01, 8) + w10 * ch(p10, 8) + w11 * ch(p11, 8);
    c.b = w00 * ch(p00, 16) + w01 * ch(p01, 16) + w10 * ch(p10, 16) + w11 * ch(p11, 16);
    return c;
  }

  /// Trilinear sample: level of detail `lod` = log2(texels per pixel), clamped to the chain.
  Rgb trilinear(float u, float v, float lod) const {
    if (!(lod > 0.0f)) return bilinear(u, v, 0);
    const float max_lod = static_cast<float>(levels_ - 1);
    if (lod >= max_lod) return bilinear(u, v, levels_ - 1);
    const int l0 = static_cast<int>(lod);
    const float a = lod - static_cast<float>(l0);
    const Rgb c0 = bilinear(u, v, l0);
    const Rgb c1 = bilinear(u, v, l0 + 1);
    return Rgb{c0.r + a * (c1.r - c0.r), c0.g + a * (c1.g - c0.g), c0.b + a * (c1.b - c0.b)};
  }

 private:
  static float ch(uint32_t p, int shift) { return static_cast<float>((p >> shift) & 0xFFu); }
  static constexpr float kInvPow2[kMaxLevels] = {1.0f,
                                                 0.5f,
                                                 0.25f,
                                                 0.125f,
                                                 0.0625f,
                                                 0.03125f,
                                                 0.015625f,
                                                 0.0078125f,
                                                 0.00390625f,
                                                 0.001953125f,
                                                 0.0009765625f,
                                                 0.00048828125f,
                                                 0.000244140625f,
                                                 0.0001220703125f,
                                                 0.00006103515625f,
                                                 0.000030517578125f};

  HeapArray<uint32_t> storage_;
  MipLevel level_[kMaxLevels];
  int levels_ = 0;
};

/// Kinds of procedural texture. Each is tileable (periodic over its size).
enum class ProceduralKind : uint8_t {
  kNoise,     ///< fBm value noise between two colours
  kStripes,   ///< soft stripes at an integer wave vector
  kTiles,     ///< tiles with grout and per-tile colour jitter
  kChecker,   ///< checkerboard with noise
  kGradient,  ///< smooth periodic colour gradient
  kText,      ///< lines of glyph-like blocks on paper (signs, books, posters)
  kWood,      ///< noise-warped grain
  kBrick,     ///< staggered bricks
  kDots,      ///< random discs on a background
  kCount
};

/// Fills `rgb` (size x size x 3) with a procedural texture of `kind` drawn from `seed`.
/// size must be a power of two >= 16.
void generate_procedural(ProceduralKind kind, uint64_t seed, int size, uint8_t* rgb);

/// Resamples a w x h RGB8 image to tw x th (area average when shrinking, bilinear when
/// enlarging). Used to bring photographs to power-of-two texture sizes.
void resample_rgb(const uint8_t* src, int w, int h, uint8_t* dst, int tw, int th);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_TEXTURE_H_
