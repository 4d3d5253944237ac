// Mip chain construction and procedural texture generators (setup time only).
#include "host/synthetic/texture.h"

#include <algorithm>
#include <cmath>

#include "host/synthetic/portable_math.h"
#include "host/synthetic/rng.h"

namespace deeptam {
namespace synthetic {

constexpr float Texture::kInvPow2[Texture::kMaxLevels];

namespace {

bool is_pow2(int v) { return v > 0 && (v & (v - 1)) == 0; }

uint32_t pack(int r, int g, int b) {
  return static_cast<uint32_t>(r) | (static_cast<uint32_t>(g) << 8) |
         (static_cast<uint32_t>(b) << 16) | 0xFF000000u;
}

}  // namespace

bool Texture::build(const uint8_t* rgb, int w, int h) {
  if (!is_pow2(w) || !is_pow2(h) || w > 4096 || h > 4096) return false;
  size_t total = 0;
  int n = 0;
  for (int lw = w, lh = h;; lw = std::max(1, lw / 2), lh = std::max(1, lh / 2)) {
    total += static_cast<size_t>(lw) * static_cast<size_t>(lh);
    ++n;
    if ((lw == 1 && lh == 1) || n == kMaxLevels) break;
  }
  storage_ = HeapArray<uint32_t>(total);
  levels_ = n;
  uint32_t* p = storage_.data();
  for (int i = 0; i < w * h; ++i) p[i] = pack(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]);
  int lw = w, lh = h;
  for (int l = 0; l < n; ++l) {
    level_[l].w = lw;
    level_[l].h = lh;
    level_[l].mask_w = static_cast<uint32_t>(lw - 1);
    level_[l].mask_h = static_cast<uint32_t>(lh - 1);
    level_[l].texels = p;
    if (l + 1 == n) break;
    const int nw = std::max(1, lw / 2), nh = std::max(1, lh / 2);
    uint32_t* q = p + static_cast<size_t>(lw) * static_cast<size_t>(lh);
    for (int y = 0; y < nh; ++y) {
      for (int x = 0; x < nw; ++x) {
        const int x0 = (2 * x) % lw, x1 = (2 * x + 1) % lw;
        const int y0 = (2 * y) % lh, y1 = (2 * y + 1) % lh;
        const uint32_t a = p[y0 * lw + x0], b = p[y0 * lw + x1];
        const uint32_t c = p[y1 * lw + x0], d = p[y1 * lw + x1];
        int out[3];
        for (int k = 0; k < 3; ++k) {
          const int s = 8 * k;
          const int sum = static_cast<int>(((a >> s) & 0xFF) + ((b >> s) & 0xFF) +
                                           ((c >> s) & 0xFF) + ((d >> s) & 0xFF));
          out[k] = (sum + 2) / 4;
        }
        q[y * nw + x] = pack(out[0], out[1], out[2]);
      }
    }
    p = q;
    lw = nw;
    lh = nh;
  }
  return true;
}

void resample_rgb(const uint8_t* src, int w, int h, uint8_t* dst, int tw, int th) {
  const double sx = static_cast<double>(w) / tw, sy = static_cast<double>(h) / th;
  for (int y = 0; y < th; ++y) {
    for (int x = 0; x < tw; ++x) {
      double acc[3] = {0, 0, 0};
      if (sx > 1.0 || sy > 1.0) {
        // Area average over the source footprint (integer grid of samples inside it).
        const int xa = static_cast<int>(x * sx),
                  xb = std::max(xa + 1, static_cast<int>((x + 1) * sx));
        const int ya = static_cast<int>(y * sy),
                  yb = std::max(ya + 1, static_cast<int>((y + 1) * sy));
        int cnt = 0;
        for (int yy = ya; yy < yb && yy < h; ++yy) {
          for (int xx = xa; xx < xb && xx < w; ++xx) {
            const uint8_t* s = src + 3 * (static_cast<size_t>(yy) * static_cast<size_t>(w) +
                                          static_cast<size_t>(xx));
            acc[0] += s[0];
            acc[1] += s[1];
            acc[2] += s[2];
            ++cnt;
          }
        }
        for (double& a : acc) a /= std::max(cnt, 1);
      } else {
        const double fx = std::clamp((x + 0.5) * sx - 0.5, 0.0, w - 1.0);
        const double fy = std::clamp((y + 0.5) * sy - 0.5, 0.0, h - 1.0);
        const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
        const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
        const double ax = fx - x0, ay = fy - y0;
        for (int k = 0; k < 3; ++k) {
          auto at = [&](int xx, int yy) {
            return static_cast<double>(src[3 * (static_cast<size_t>(yy) * static_cast<size_t>(w) +
                                                static_cast<size_t>(xx)) +
                                           static_cast<size_t>(k)]);
          };
          acc[k] = (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x1, y0)) +
                   ay * ((1 - ax) * at(x0, y1) + ax * at(x1, y1));
        }
      }
      uint8_t* d =
          dst + 3 * (static_cast<size_t>(y) * static_cast<size_t>(tw) + static_cast<size_t>(x));
      for (int k = 0; k < 3; ++k) d[k] = static_cast<uint8_t>(std::clamp(acc[k] + 0.5, 0.0, 255.0));
    }
  }
}

namespace {

struct Col {
  double r, g, b;
};

Col lerp(const Col& a, const Col& b, double t) {
  return Col{a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

Col scale(const Col& a, double s) { return Col{a.r * s, a.g * s, a.b * s}; }

Col hsv(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s;
  const double hp = h * 6.0;
  const double x = c * (1.0 - std::fabs(std::fmod(hp, 2.0) - 1.0));
  Col o{0, 0, 0};
  if (hp < 1)
    o = {c, x, 0};
  else if (hp < 2)
    o = {x, c, 0};
  else if (hp < 3)
    o = {0, c, x};
  else if (hp < 4)
    o = {0, x, c};
  else if (hp < 5)
    o = {x, 0, c};
  else
    o = {c, 0, x};
  const double m = v - c;
  return Col{(o.r + m) * 255.0, (o.g + m) * 255.0, (o.b + m) * 255.0};
}

// A plausible indoor colour: mostly muted, sometimes saturated.
Col random_colour(Pcg32& rng) {
  const double s = rng.chance(0.25) ? rng.uniform(0.4, 0.9) : rng.uniform(0.0, 0.35);
  const double v = rng.uniform(0.3, 0.95);
  const double h = rng.uniform();
  return hsv(h, s, v);
}

// Periodic value noise: lattice period `period` (divides size), smoothstep interpolation.
class PeriodicNoise {
 public:
  PeriodicNoise(uint64_t seed, int size) : seed_(seed), size_(size) {}
  double value(double x, double y, int period, int octave) const {
    const double cell = static_cast<double>(size_) / period;
    const double gx = x / cell, gy = y / cell;
    const double fx = std::floor(gx), fy = std::floor(gy);
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
    const double tx = smooth(gx - fx), ty = smooth(gy - fy);
    const double a = lattice(ix, iy, period, octave), b = lattice(ix + 1, iy, period, octave);
    const double c = lattice(ix, iy + 1, period, octave),
                 d = lattice(ix + 1, iy + 1, period, octave);
    return (1 - ty) * ((1 - tx) * a + tx * b) + ty * ((1 - tx) * c + tx * d);
  }
  // fBm in [0, 1] with `octaves` octaves starting at period `base`.
  double fbm(double x, double y, int base, int octaves, double gain) const {
    double sum = 0, amp = 1, norm = 0;
    int period = base;
    for (int o = 0; o < octaves && period <= size_; ++o) {
      sum += amp * value(x, y, period, o);
      norm += amp;
      amp *= gain;
      period *= 2;
    }
    return norm > 0 ? sum / norm : 0.5;
  }

 private:
  static double smooth(double t) { return t * t * (3 - 2 * t); }
  double lattice(int ix, int iy, int period, int octave) const {
    const uint64_t kx = static_cast<uint64_t>(((ix % period) + period) % period);
    const uint64_t ky = static_cast<uint64_t>(((iy % period) + period) % period);
    return static_cast<double>(u01_from_bits(hash3(seed_ + static_cast<uint64_t>(octave), kx, ky)));
  }
  uint64_t seed_;
  int size_;
};

void put(uint8_t* rgb, int size, int x, int y, const Col& c) {
  uint8_t* p =
      rgb + 3 * (static_cast<size_t>(y) * static_cast<size_t>(size) + static_cast<size_t>(x));
  p[0] = static_cast<uint8_t>(std::clamp(c.r + 0.5, 0.0, 255.0));
  p[1] = static_cast<uint8_t>(std::clamp(c.g + 0.5, 0.0, 255.0));
  p[2] = static_cast<uint8_t>(std::clamp(c.b + 0.5, 0.0, 255.0));
}

Col get(const uint8_t* rgb, int size, int x, int y) {
  const uint8_t* p =
      rgb + 3 * (static_cast<size_t>(y) * static_cast<size_t>(size) + static_cast<size_t>(x));
  return Col{static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])};
}

int pow2_between(Pcg32& rng, int lo_log2, int hi_log2) { return 1 << rng.range(lo_log2, hi_log2); }

}  // namespace

void generate_procedural(ProceduralKind kind, uint64_t seed, int size, uint8_t* rgb) {
  Pcg32 rng(seed, 0x7E47u);
  const PeriodicNoise noise(mix64(seed ^ 0xA11CEull), size);
  const int log2s = static_cast<int>(std::lround(std::log2(size)));
  const Col c0 = random_colour(rng), c1 = random_colour(rng), c2 = random_colour(rng);
  const double grain = rng.uniform(0.03, 0.15);  // fine noise amplitude, relative
  const int fine_base = pow2_between(rng, 4, std::max(4, log2s - 2));
  auto fine = [&](int x, int y) {
    return 1.0 + grain * (2.0 * noise.fbm(x, y, fine_base, 3, 0.5) - 1.0);
  };

  switch (kind) {
    case ProceduralKind::kNoise: {
      const int base = pow2_between(rng, 1, 4);
      const int oct = rng.range(3, 6);
      const double gain = rng.uniform(0.4, 0.65);
      const double contrast = rng.uniform(1.0, 3.0);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          double t = noise.fbm(x, y, base, oct, gain);
          t = std::clamp(0.5 + (t - 0.5) * contrast, 0.0, 1.0);
          put(rgb, size, x, y, lerp(c0, c1, t));
        }
      break;
    }
    case ProceduralKind::kStripes: {
      const int kx = rng.range(0, 6), ky = kx == 0 ? rng.range(1, 6) : rng.range(0, 6);
      const double duty = rng.uniform(0.2, 0.8), soft = rng.uniform(0.01, 0.08);
      const bool three = rng.chance(0.4);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const double ph = (kx * (x + 0.5) + ky * (y + 0.5)) / size;
          const double f = ph - std::floor(ph);
          const double t = std::clamp((f - duty) / soft + 0.5, 0.0, 1.0) *
                           std::clamp((1.0 - f) / soft + 0.5, 0.0, 1.0);
          Col c = lerp(c0, c1, t);
          if (three && f < 0.1) c = c2;
          put(rgb, size, x, y, scale(c, fine(x, y)));
        }
      break;
    }
    case ProceduralKind::kTiles:
    case ProceduralKind::kChecker: {
      const int n = pow2_between(rng, 1, 4);
      const int tile = size / n;
      const int grout = kind == ProceduralKind::kTiles
                            ? std::max(1, static_cast<int>(tile * rng.uniform(0.02, 0.08)))
                            : 0;
      const double jitter = rng.uniform(0.0, 0.25);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const int tx = x / tile, ty = y / tile;
          Col c;
          if (kind == ProceduralKind::kChecker) {
            c = ((tx + ty) & 1) ? c0 : c1;
          } else {
            const double j =
                1.0 +
                jitter * (2.0 * static_cast<double>(u01_from_bits(hash3(
                                    seed, static_cast<uint64_t>(tx), static_cast<uint64_t>(ty)))) -
                          1.0);
            c = scale(c0, j);
            if (x % tile < grout || y % tile < grout) c = c1;
          }
          put(rgb, size, x, y, scale(c, fine(x, y)));
        }
      break;
    }
    case ProceduralKind::kGradient: {
      const double phx = rng.uniform(), phy = rng.uniform();
      const int kx = rng.range(1, 2), ky = rng.range(0, 2);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const double a =
              0.5 + 0.5 * portable::cos(2 * M_PI * (kx * x / static_cast<double>(size) + phx));
          const double b =
              0.5 + 0.5 * portable::cos(2 * M_PI * (ky * y / static_cast<double>(size) + phy));
          Col c = lerp(lerp(c0, c1, a), c2, 0.5 * b);
          put(rgb, size, x, y, scale(c, fine(x, y)));
        }
      break;
    }
    case ProceduralKind::kText: {
      // Paper, then lines of "words": glyphs are random 5x7 bitmaps from a per-texture font.
      const double paper_v = rng.uniform(0.75, 0.97);
      const double paper_s = rng.uniform(0.0, 0.15);
      const double paper_h = rng.uniform(0.05, 0.15);
      Col paper = hsv(paper_h, paper_s, paper_v);
      Col ink = c0;
      if (rng.chance(0.7)) {
        const double dark_v = rng.uniform(0.0, 0.25);
        const double dark_s = rng.uniform(0, 0.5);
        const double dark_h = rng.uniform();
        const Col dark = hsv(dark_h, dark_s, dark_v);
        ink = dark;
      }
      if (rng.chance(0.2)) std::swap(paper, ink);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) put(rgb, size, x, y, scale(paper, fine(x, y)));
      uint64_t font[26];
      for (uint64_t& g : font) g = rng.next_u64();
      const int px = rng.range(1, std::max(1, size / 128));  // glyph pixel size
      const int gw = 6 * px, gh = 9 * px;
      const int lines = size / gh;
      for (int l = 0; l < lines; ++l) {
        const bool heading = rng.chance(0.1);
        const int s = heading ? 2 : 1;
        if (heading && l + 1 >= lines) break;
        int x = rng.range(0, 3) * gw;
        const int line_end = size - rng.range(0, 8) * gw;
        while (x + gw * s < line_end) {
          const int len = rng.range(1, 9);
          for (int k = 0; k < len && x + gw * s < line_end; ++k, x += gw * s) {
            const uint64_t g = font[rng.below(26)];
            for (int gy = 0; gy < 7; ++gy)
              for (int gx = 0; gx < 5; ++gx) {
                if (!((g >> (gy * 5 + gx)) & 1u)) continue;
                for (int yy = 0; yy < px * s; ++yy)
                  for (int xx = 0; xx < px * s; ++xx) {
                    const int X = (x + (gx * px * s) + xx) % size;
                    const int Y = (l * gh + gy * px * s + yy) % size;
                    put(rgb, size, X, Y, ink);
                  }
              }
          }
          x += gw * s;  // space
        }
        if (heading) ++l;
      }
      break;
    }
    case ProceduralKind::kWood: {
      const int rings = rng.range(4, 16);
      const double warp = rng.uniform(0.5, 3.0);
      const double light_v = rng.uniform(0.5, 0.85);
      const double light_s = rng.uniform(0.3, 0.6);
      const double light_h = rng.uniform(0.05, 0.11);
      const Col light = hsv(light_h, light_s, light_v);
      const Col dark = scale(light, rng.uniform(0.45, 0.75));
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const double n = noise.fbm(x, y, 2, 4, 0.5);
          const double ph = rings * (y / static_cast<double>(size)) + warp * n;
          const double t = 0.5 + 0.5 * portable::sin(2 * M_PI * ph);
          put(rgb, size, x, y, scale(lerp(light, dark, t * t), fine(x, y)));
        }
      break;
    }
    case ProceduralKind::kBrick: {
      const int rows = pow2_between(rng, 3, 4), cols = rows / 2;
      const int bh = size / rows, bw = size / cols;
      const int mortar = std::max(1, bh / 8);
      const double base_v = rng.uniform(0.3, 0.7);
      const double base_s = rng.uniform(0.3, 0.7);
      const double base_h = rng.uniform(0.0, 0.08);
      const Col base = hsv(base_h, base_s, base_v);
      const Col mort = hsv(0.1, 0.05, rng.uniform(0.5, 0.85));
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const int r = y / bh;
          const int xs = (x + ((r & 1) ? bw / 2 : 0)) % size;
          const int c = xs / bw;
          const double j =
              0.8 + 0.4 * static_cast<double>(u01_from_bits(
                              hash3(seed, static_cast<uint64_t>(r), static_cast<uint64_t>(c))));
          Col col = scale(base, j);
          if (y % bh < mortar || xs % bw < mortar) col = mort;
          put(rgb, size, x, y, scale(col, fine(x, y)));
        }
      break;
    }
    case ProceduralKind::kDots:
    case ProceduralKind::kCount: {
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) put(rgb, size, x, y, scale(c0, fine(x, y)));
      const int n = rng.range(8, 80);
      for (int i = 0; i < n; ++i) {
        const double cx = rng.uniform(0, size), cy = rng.uniform(0, size);
        const double rad = rng.uniform(2.0, size / 8.0);
        const Col c = rng.chance(0.5) ? c1 : c2;
        const int r = static_cast<int>(rad) + 1;
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            const double d = std::sqrt(static_cast<double>(dx * dx + dy * dy)) - rad;
            if (d > 0.5) continue;
            const int X = ((static_cast<int>(cx) + dx) % size + size) % size;
            const int Y = ((static_cast<int>(cy) + dy) % size + size) % size;
            const double a = std::clamp(0.5 - d, 0.0, 1.0);
            put(rgb, size, X, Y, lerp(get(rgb, size, X, Y), c, a));
          }
      }
      break;
    }
  }
}

}  // namespace synthetic
}  // namespace deeptam
