// Renderer: visibility-buffer rasterisation, deferred shading, sensor model.
#include "host/synthetic/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "host/synthetic/portable_math.h"
#include "host/synthetic/rng.h"

namespace deeptam {
namespace synthetic {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Intrinsics canonical_intrinsics(int width, int height) {
  Intrinsics k;
  k.fx = 0.89115971 * width;
  k.fy = 1.18821287 * height;
  k.cx = 0.5 * width;
  k.cy = 0.5 * height;
  k.width = width;
  k.height = height;
  return k;
}

RenderOptions clean_render_options() {
  RenderOptions o;
  o.vignetting = 0.0f;
  o.read_noise = 0.0f;
  o.shot_noise = 0.0f;
  return o;
}

const char* depth_sensor_name(DepthSensor s) {
  switch (s) {
    case DepthSensor::kExact:
      return "exact";
    case DepthSensor::kStructuredLight:
      return "structured-light";
    case DepthSensor::kTimeOfFlight:
      return "tof";
    case DepthSensor::kActiveStereo:
      return "active-stereo";
  }
  return "?";
}

bool parse_depth_sensor(const char* name, DepthSensor* out) {
  for (DepthSensor s : {DepthSensor::kExact, DepthSensor::kStructuredLight,
                        DepthSensor::kTimeOfFlight, DepthSensor::kActiveStereo}) {
    if (std::strcmp(name, depth_sensor_name(s)) == 0) {
      *out = s;
      return true;
    }
  }
  return false;
}

bool depth_is_post_processed(const RenderOptions& o) {
  return o.depth_noise || o.depth_holes || o.min_depth > 0 || o.max_depth > 0 ||
         o.depth_sensor != DepthSensor::kExact || o.depth_hole_fraction > 0 ||
         o.depth_shift_x != 0 || o.depth_shift_y != 0;
}

bool uses_effects(const RenderOptions& o) {
  return o.motion_blur > 0.0f || o.ao || o.supersample != 1;
}

Status Renderer::prepare(const Scene* scene, const Intrinsics& k) {
  return prepare(scene, k, RenderOptions());
}

Status Renderer::prepare(const Scene* scene, const Intrinsics& k, const RenderOptions& options) {
  if (!scene || k.width <= 0 || k.height <= 0 || !(k.fx > 0) || !(k.fy > 0)) {
    return Status::kInvalidArgument;
  }
  if (options.supersample < 1 || options.supersample > 4 || !(options.motion_blur >= 0.0f) ||
      options.motion_blur > 1.0f ||
      (options.motion_blur > 0.0f && (options.blur_samples < 2 || options.blur_samples > 64))) {
    return Status::kInvalidArgument;
  }
  scene_ = scene;
  k_ = k;
  face_cam_.resize(static_cast<size_t>(scene->face_count()));
  tris_.resize(static_cast<size_t>(scene->triangle_count()) * 2);
  const size_t n = static_cast<size_t>(k.width) * static_cast<size_t>(k.height);
  inv_z_.resize(n);
  id_.resize(n);
  hole_mask_.resize(n);
  ray_x_.resize(static_cast<size_t>(k.width));
  ray_y_.resize(static_cast<size_t>(k.height));
  for (int x = 0; x < k.width; ++x)
    ray_x_[static_cast<size_t>(x)] = static_cast<float>((x + 0.5 - k.cx) / k.fx);
  for (int y = 0; y < k.height; ++y)
    ray_y_[static_cast<size_t>(y)] = static_cast<float>((y + 0.5 - k.cy) / k.fy);
  sub_.reset();
  sub_scale_ = 0;
  if (uses_effects(options)) {
    // Colour goes through a child renderer at S x the resolution (S = 1 too), writing
    // pre-sensor colour that this renderer averages; depth stays on the plain path.
    const int S = options.supersample;
    Intrinsics ks = k;
    ks.fx *= S, ks.fy *= S, ks.cx *= S, ks.cy *= S;
    ks.width *= S, ks.height *= S;
    sub_ = std::make_unique<Renderer>();
    sub_->linear_ = true;
    DEEPTAM_RETURN_IF_ERROR(sub_->prepare(scene, ks));
    sub_->lin_.resize(static_cast<size_t>(ks.width) * static_cast<size_t>(ks.height) * 3);
    acc_.resize(n * 3);
    cov_.resize(n);
    sub_scale_ = S;
  }
  return Status::kOk;
}

namespace {

inline void store3(float* dst, const Vector3d& v) {
  dst[0] = static_cast<float>(v.x());
  dst[1] = static_cast<float>(v.y());
  dst[2] = static_cast<float>(v.z());
}

// log2 for positive normal floats, to ~0.01: exponent plus a quadratic in the mantissa.
// Bit arithmetic only, so identical everywhere.
inline float fast_log2(float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const int e = static_cast<int>((bits >> 23) & 0xFFu) - 127;
  const float m = static_cast<float>(bits & 0x7FFFFFu) * (1.0f / 8388608.0f);
  return static_cast<float>(e) + m * (1.3465552f - 0.3465552f * m);
}

// Per-band constants of the colour sensor model.
struct Sensor {
  bool on = false, noise = false;
  float gain = 1, vignetting = 0, read_var = 0, shot = 0;
  double r2n = 0, cx = 0;
};

Sensor make_sensor(const RenderOptions& o, float exposure, double cx, double cy) {
  Sensor s;
  s.gain = o.gain * exposure;
  s.on = s.gain != 1.0f || o.vignetting != 0.0f || o.read_noise > 0.0f || o.shot_noise > 0.0f;
  s.noise = o.read_noise > 0.0f || o.shot_noise > 0.0f;
  s.vignetting = o.vignetting;
  s.read_var = o.read_noise * o.read_noise;
  s.shot = o.shot_noise;
  s.r2n = 1.0 / (cx * cx + cy * cy);
  s.cx = cx;
  return s;
}

// Gain x exposure x vignetting, then read + shot noise from a hash of (key, pixel).
inline void apply_sensor(const Sensor& s, float* col, int x, float dy2, size_t p, uint64_t key) {
  if (!s.on) return;
  const float dx = static_cast<float>((x + 0.5 - s.cx) * (x + 0.5 - s.cx) * s.r2n);
  const float g = s.gain * (1.0f - s.vignetting * (dx + dy2));
  uint64_t h = s.noise ? mix64(key ^ (static_cast<uint64_t>(p) * 0x9E3779B97F4A7C15ull)) : 0;
  for (int c = 0; c < 3; ++c) {
    float& ch = col[c];
    ch *= g;
    if (s.noise) {
      const float var = s.read_var + s.shot * std::max(ch, 0.0f);
      ch += std::sqrt(var) * gauss_from_bits(h);
      h = mix64(h);
    }
  }
}

inline uint8_t to_u8(float v) {
  const float r = v + 0.5f;
  if (!(r > 0.0f)) return 0;
  if (r >= 255.0f) return 255;
  return static_cast<uint8_t>(r);
}

}  // namespace

void Renderer::setup_frame(const Eigen::Isometry3d& T_c2w) {
  const Matrix3d Rwc = T_c2w.linear().transpose();  // world -> camera
  const Vector3d c = T_c2w.translation();
  const Scene& s = *scene_;
  const Vector3d L = s.to_light();
  light_cam_ = (Rwc * L).cast<float>();
  for (int i = 0; i < s.face_count(); ++i) {
    const Face& f = s.face(i);
    FaceCam& fc = face_cam_[static_cast<size_t>(i)];
    const double dc = f.d - f.n.dot(c);
    fc.visible = dc < -1e-9;  // camera strictly on the visible side
    if (!fc.visible) continue;
    const Vector3d kn = (Rwc * f.n) / dc;
    fc.kx = static_cast<float>(kn.x());
    fc.ky = static_cast<float>(kn.y());
    fc.kz = static_cast<float>(kn.z());
    store3(fc.au, Rwc * f.su);
    store3(fc.av, Rwc * f.sv);
    fc.bu = static_cast<float>(f.su.dot(c) + f.ou);
    fc.bv = static_cast<float>(f.sv.dot(c) + f.ov);
    const double shade = s.ambient() + s.diffuse() * std::max(0.0, f.n.dot(L));
    fc.ambient_share = static_cast<float>(s.ambient() / std::max(shade, 1e-9));
    fc.smooth = f.smooth;
    for (int k = 0; k < 3; ++k)
      fc.colour[k] = f.tint[k] * static_cast<float>(f.smooth ? 1.0 : shade);
    if (f.smooth) {
      store3(fc.axis_p, Rwc * (f.axis_point - c));
      store3(fc.axis_d, Rwc * f.axis_dir);
    }
    fc.tex = &s.textures().get(f.texture);
  }

  // Transform, near-clip and project the triangles of visible faces.
  const double nearz = opt_->near_plane > 0 ? static_cast<double>(opt_->near_plane) : 1e-3;
  const int W = k_.width, H = k_.height;
  tri_count_ = 0;
  for (int t = 0; t < s.triangle_count(); ++t) {
    const Triangle& tri = s.triangle(t);
    if (!face_cam_[static_cast<size_t>(tri.face)].visible) continue;
    Vector3d v[3];
    bool in[3];
    int n_in = 0;
    for (int j = 0; j < 3; ++j) {
      v[j] = Rwc * (tri.v[j] - c);
      in[j] = v[j].z() > nearz;
      n_in += in[j];
    }
    if (n_in == 0) continue;
    // Clipped polygon (at most 4 vertices). Intersections are always computed from the inside
    // vertex, so a shared edge clips to the same point in both of its triangles.
    Vector3d poly[4];
    int np = 0;
    for (int j = 0; j < 3; ++j) {
      const int k = (j + 1) % 3;
      if (in[j]) poly[np++] = v[j];
      if (in[j] != in[k]) {
        const Vector3d& a = in[j] ? v[j] : v[k];
        const Vector3d& b = in[j] ? v[k] : v[j];
        const double u = (nearz - a.z()) / (b.z() - a.z());
        poly[np++] = a + u * (b - a);
      }
    }
    double px[4], py[4];
    for (int j = 0; j < np; ++j) {
      px[j] = k_.fx * poly[j].x() / poly[j].z() + k_.cx;
      py[j] = k_.fy * poly[j].y() / poly[j].z() + k_.cy;
    }
    for (int f0 = 1; f0 + 1 < np; ++f0) {
      int idx[3] = {0, f0, f0 + 1};
      const double area = (px[idx[1]] - px[idx[0]]) * (py[idx[2]] - py[idx[0]]) -
                          (py[idx[1]] - py[idx[0]]) * (px[idx[2]] - px[idx[0]]);
      if (!(std::fabs(area) > 1e-12)) continue;
      if (area < 0) std::swap(idx[1], idx[2]);
      double xmn = 1e300, xmx = -1e300, ymn = 1e300, ymx = -1e300;
      for (int j : idx) {
        xmn = std::min(xmn, px[j]);
        xmx = std::max(xmx, px[j]);
        ymn = std::min(ymn, py[j]);
        ymx = std::max(ymx, py[j]);
      }
      if (xmx < 0 || ymx < 0 || xmn > W || ymn > H) continue;
      ScreenTri& st = tris_[static_cast<size_t>(tri_count_)];
      for (int e = 0; e < 3; ++e) {
        const int i0 = idx[e], i1 = idx[(e + 1) % 3];
        st.a[e] = py[i0] - py[i1];
        st.b[e] = px[i1] - px[i0];
        st.c[e] = px[i0] * py[i1] - px[i1] * py[i0];
      }
      st.xmin = std::max(0, static_cast<int>(std::floor(xmn)));
      st.xmax = std::min(W - 1, static_cast<int>(std::ceil(xmx)));
      st.ymin = std::max(0, static_cast<int>(std::floor(ymn)));
      st.ymax = std::min(H - 1, static_cast<int>(std::ceil(ymx)));
      st.face = tri.face;
      ++tri_count_;
    }
  }
}

void Renderer::raster_band(int y0, int y1) {
  const int W = k_.width;
  for (int y = y0; y < y1; ++y) {
    float* z = inv_z_.data() + static_cast<size_t>(y) * static_cast<size_t>(W);
    int32_t* id = id_.data() + static_cast<size_t>(y) * static_cast<size_t>(W);
    std::fill(z, z + W, 0.0f);
    std::fill(id, id + W, -1);
  }
  const float* rx = ray_x_.data();
  for (int t = 0; t < tri_count_; ++t) {
    const ScreenTri& st = tris_[static_cast<size_t>(t)];
    const int ya = std::max(st.ymin, y0), yb = std::min(st.ymax, y1 - 1);
    if (ya > yb) continue;
    const FaceCam& fc = face_cam_[static_cast<size_t>(st.face)];
    for (int y = ya; y <= yb; ++y) {
      const double yc = y + 0.5;
      // Span of pixel centres inside all three edges. Top-left style tie rule: on an edge with
      // a > 0 a centre exactly on the edge is inside, with a < 0 outside; a shared edge has
      // exactly negated coefficients in its two triangles, so every centre goes to exactly one.
      double lo = st.xmin, hi = st.xmax;
      bool empty = false;
      for (int e = 0; e < 3; ++e) {
        const double a = st.a[e];
        const double w0 = st.b[e] * yc + st.c[e];
        if (a == 0.0) {
          if (w0 < 0.0 || (w0 == 0.0 && !(st.b[e] > 0.0))) empty = true;
          continue;
        }
        const double xe = std::clamp(-w0 / a, -1e7, 1e7);
        const double edge = std::ceil(xe - 0.5);
        if (a > 0)
          lo = std::max(lo, edge);
        else
          hi = std::min(hi, edge - 1.0);
      }
      if (empty || lo > hi) continue;
      const int xa = static_cast<int>(lo), xb = static_cast<int>(hi);
      float* z = inv_z_.data() + static_cast<size_t>(y) * static_cast<size_t>(k_.width);
      int32_t* id = id_.data() + static_cast<size_t>(y) * static_cast<size_t>(k_.width);
      const float row = fc.ky * ray_y_[static_cast<size_t>(y)] + fc.kz;
      for (int x = xa; x <= xb; ++x) {
        const float iz = fc.kx * rx[x] + row;
        if (iz > z[x]) {
          z[x] = iz;
          id[x] = st.face;
        }
      }
    }
  }
}

void Renderer::shade_band(int y0, int y1, const FrameView& out) {
  const int W = k_.width;
  const RenderOptions& o = *opt_;
  const Scene& s = *scene_;
  const float inv_fx = static_cast<float>(1.0 / k_.fx), inv_fy = static_cast<float>(1.0 / k_.fy);
  const float amb = static_cast<float>(s.ambient()), dif = static_cast<float>(s.diffuse());
  const Sensor sensor = make_sensor(o, exposure_, k_.cx, k_.cy);
  const double r2n = sensor.r2n;
  const bool ao = linear_ && o.ao && o.shading;
  const bool depth_direct = !depth_is_post_processed(o);
  for (int y = y0; y < y1; ++y) {
    const size_t row = static_cast<size_t>(y) * static_cast<size_t>(W);
    const float ry = ray_y_[static_cast<size_t>(y)];
    const float dy2 = static_cast<float>((y + 0.5 - k_.cy) * (y + 0.5 - k_.cy) * r2n);
    for (int x = 0; x < W; ++x) {
      const size_t p = row + static_cast<size_t>(x);
      const int32_t f = id_[p];
      if (out.face) out.face[p] = f;
      if (f < 0) {
        if (linear_) lin_[3 * p] = -1.0f;  // no surface: not averaged in
        if (out.rgb) out.rgb[3 * p] = out.rgb[3 * p + 1] = out.rgb[3 * p + 2] = 0;
        if (out.depth && depth_direct) out.depth[p] = 0.0f;
        continue;
      }
      const FaceCam& fc = face_cam_[static_cast<size_t>(f)];
      const float z = 1.0f / inv_z_[p];
      if (out.depth && depth_direct) out.depth[p] = z;
      if (!out.rgb && !linear_) continue;
      const float rx = ray_x_[static_cast<size_t>(x)];
      const float A = fc.au[0] * rx + fc.au[1] * ry + fc.au[2];
      const float B = fc.av[0] * rx + fc.av[1] * ry + fc.av[2];
      const float u = z * A + fc.bu, v = z * B + fc.bv;
      Rgb c;
      if (o.mipmap) {
        // d(u)/d(pixel x) = z/fx * (au.x - A * kx * z), from u = z A + bu and dz/drx = -kx z^2.
        const float zx = z * inv_fx, zy = z * inv_fy;
        const float dudx = zx * (fc.au[0] - A * fc.kx * z), dvdx = zx * (fc.av[0] - B * fc.kx * z);
        const float dudy = zy * (fc.au[1] - A * fc.ky * z), dvdy = zy * (fc.av[1] - B * fc.ky * z);
        const float rho2 = std::max(dudx * dudx + dvdx * dvdx, dudy * dudy + dvdy * dvdy);
        const float lod = rho2 > 1.0f ? 0.5f * fast_log2(rho2) : 0.0f;
        c = fc.tex->trilinear(u, v, lod);
      } else {
        c = fc.tex->bilinear(u, v, 0);
      }
      float shade = 1.0f;
      if (fc.smooth && o.shading) {
        const float P[3] = {z * rx - fc.axis_p[0], z * ry - fc.axis_p[1], z - fc.axis_p[2]};
        const float t = P[0] * fc.axis_d[0] + P[1] * fc.axis_d[1] + P[2] * fc.axis_d[2];
        const float n[3] = {P[0] - t * fc.axis_d[0], P[1] - t * fc.axis_d[1],
                            P[2] - t * fc.axis_d[2]};
        const float nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        const float nl = n[0] * light_cam_.x() + n[1] * light_cam_.y() + n[2] * light_cam_.z();
        shade = amb + (nl > 0.0f && nn > 0.0f ? dif * nl / std::sqrt(nn) : 0.0f);
      }
      float col[3];
      if (o.shading) {
        col[0] = c.r * fc.colour[0] * shade;
        col[1] = c.g * fc.colour[1] * shade;
        col[2] = c.b * fc.colour[2] * shade;
      } else {
        const Face& face = s.face(f);
        col[0] = c.r * face.tint[0];
        col[1] = c.g * face.tint[1];
        col[2] = c.b * face.tint[2];
      }
      if (linear_) {
        if (ao) {
          // Occlusion darkens the ambient share of the light only.
          const float share = fc.smooth ? amb / std::max(shade, 1e-6f) : fc.ambient_share;
          const float a = 1.0f - share * (1.0f - occlusion(x, y, z, fc));
          for (float& ch : col) ch *= a;
        }
        std::memcpy(&lin_[3 * p], col, sizeof col);
        continue;
      }
      apply_sensor(sensor, col, x, dy2, p, noise_key_);
      out.rgb[3 * p] = to_u8(col[0]);
      out.rgb[3 * p + 1] = to_u8(col[1]);
      out.rgb[3 * p + 2] = to_u8(col[2]);
    }
  }
}

void Renderer::depth_band(int y0, int y1, const FrameView& out) {
  const RenderOptions& o = *opt_;
  const int W = k_.width, H = k_.height;
  auto zat = [&](int x, int y) -> float {
    x += o.depth_shift_x;
    y += o.depth_shift_y;
    if (x < 0 || y < 0 || x >= W || y >= H) return 0.0f;
    const float iz =
        inv_z_[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)];
    return iz > 0.0f ? 1.0f / iz : 0.0f;
  };
  const float fx = static_cast<float>(k_.fx);
  const uint64_t key = mix64(noise_key_ ^ 0xDE97Bull);
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x);
      float z = zat(x, y);
      const uint64_t h = mix64(key + p * 0xD6E8FEB86659FD93ull);
      if (z > 0.0f && o.depth_holes) {
        const float zl = zat(x - 1, y), zr = zat(x + 1, y), zu = zat(x, y - 1), zd = zat(x, y + 1);
        // Projector shadow: the IR pattern misses pixels just right of a closer surface.
        const int reach = 1 + static_cast<int>((h >> 8) % 3u);
        bool hole = false;
        for (int k = 1; k <= reach && !hole; ++k) {
          const float zn = zat(x - k, y);
          hole = zn > 0.0f && zn < 0.93f * z;
        }
        // Mixed pixels at any depth edge drop out half the time.
        const float jump = 0.05f * z;
        const bool edge = std::fabs(zl - z) > jump || std::fabs(zr - z) > jump ||
                          std::fabs(zu - z) > jump || std::fabs(zd - z) > jump;
        if (edge && (h & 1u)) hole = true;
        // Grazing angle: |grad z| * f / z beyond tan(80 deg).
        if (!edge && zl > 0 && zr > 0 && zu > 0 && zd > 0) {
          const float gx = 0.5f * (zr - zl), gy = 0.5f * (zd - zu);
          const float slope = std::sqrt(gx * gx + gy * gy) * fx / z;
          if (slope > 5.67f) hole = true;
        }
        // Random dropouts (specular/dark surfaces).
        if (((h >> 16) & 0x3FFu) < 5u) hole = true;
        if (hole) z = 0.0f;
      }
      if (z > 0.0f && o.depth_noise) {
        // Axial noise of a Kinect v1 (Nguyen et al. 2012), then 1/8-pixel disparity steps.
        const float zz = std::max(z, 0.4f) - 0.4f;
        const float sigma = 0.0012f + 0.0019f * zz * zz;
        z += sigma * gauss_from_bits(mix64(h));
        const float bf8 = 348.0f;  // baseline 7.5 cm x f 580 px x 8 subpixel steps
        const float q = std::floor(bf8 / z + 0.5f);
        z = q > 0.0f ? bf8 / q : 0.0f;
      }
      if (z > 0.0f && o.depth_sensor == DepthSensor::kTimeOfFlight) z = tof_depth(x, y, z, h, out);
      if (z > 0.0f && o.depth_sensor == DepthSensor::kActiveStereo) {
        z = stereo_depth(x, y, z, h, out);
      }
      if (z > 0.0f && o.depth_hole_fraction > 0.0f && hole_mask_[p]) z = 0.0f;
      if ((o.min_depth > 0.0f && z < o.min_depth) || (o.max_depth > 0.0f && z > o.max_depth))
        z = 0.0f;
      out.depth[p] = z;
    }
  }
}

float Renderer::luminance(const FrameView& out, int x, int y) const {
  x = std::clamp(x, 0, k_.width - 1);
  y = std::clamp(y, 0, k_.height - 1);
  const uint8_t* c = out.rgb + 3 * (static_cast<size_t>(y) * static_cast<size_t>(k_.width) +
                                    static_cast<size_t>(x));
  return 0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2];
}

// Time of flight (Kinect v2 / Azure Kinect class): a pixel across a depth edge integrates the
// returns of both surfaces (a "flying pixel" between them); dark surfaces return too little
// light; multipath and the modulation give a small positive bias; noise grows slowly with z.
float Renderer::tof_depth(int x, int y, float z, uint64_t h, const FrameView& out) const {
  const int W = k_.width, H = k_.height;
  float zn = 0.0f;  // the neighbour across the strongest depth edge
  const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
  for (int i = 0; i < 4; ++i) {
    if (nx[i] < 0 || ny[i] < 0 || nx[i] >= W || ny[i] >= H) continue;
    const float iz =
        inv_z_[static_cast<size_t>(ny[i]) * static_cast<size_t>(W) + static_cast<size_t>(nx[i])];
    const float zi = iz > 0.0f ? 1.0f / iz : 0.0f;
    if (zi > 0.0f && std::fabs(zi - z) > std::fabs(zn - z)) zn = zi;
  }
  if (zn > 0.0f && std::fabs(zn - z) > 0.05f * z && ((h >> 20) & 3u) != 0u) {
    const float t = 0.15f + 0.7f * static_cast<float>((h >> 24) & 0xFFFFu) / 65535.0f;
    z += t * (zn - z);
  }
  if (out.rgb != nullptr) {
    const float dark = (32.0f - luminance(out, x, y)) / 20.0f;  // 1 at L <= 12, 0 at L >= 32
    if (dark > static_cast<float>((h >> 40) & 0xFFFFu) / 65535.0f) return 0.0f;
  }
  const float sigma = 0.003f + 0.002f * z;
  z = 1.01f * z + 0.004f + sigma * gauss_from_bits(mix64(h ^ 0x70F70F70Full));
  return z > 0.0f ? z : 0.0f;
}

// Active stereo (RealSense D4xx class): block matching fails where the image has no texture and
// at occlusion edges; disparity noise of 0.08 px over a 5 cm baseline, 1/16-px disparity steps.
float Renderer::stereo_depth(int x, int y, float z, uint64_t h, const FrameView& out) const {
  if (out.rgb != nullptr) {
    float texture = 0.0f;  // mean |horizontal + vertical luminance step| over a 7x7 window
    for (int dy = -3; dy <= 3; ++dy) {
      for (int dx = -3; dx <= 3; ++dx) {
        const float c = luminance(out, x + dx, y + dy);
        texture += std::fabs(luminance(out, x + dx + 1, y + dy) - c) +
                   std::fabs(luminance(out, x + dx, y + dy + 1) - c);
      }
    }
    if (texture / 49.0f < 3.0f) return 0.0f;
  }
  const int W = k_.width;
  if (x + 1 < W) {
    const float iz =
        inv_z_[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x + 1)];
    if (iz > 0.0f && std::fabs(1.0f / iz - z) > 0.05f * z && ((h >> 12) & 1u)) return 0.0f;
  }
  const float fb = static_cast<float>(k_.fx) * 0.05f;
  float d = fb / z + 0.08f * gauss_from_bits(mix64(h ^ 0x57E4E057ull));
  d = std::floor(d * 16.0f + 0.5f) / 16.0f;
  return d > 0.0f ? fb / d : 0.0f;
}

// Blob dropouts: discs of radius r0 * [0.5, 1.5) centred uniformly over the image grown by r0.
// A Boolean model covers 1 - exp(-N E[pi r^2] / A) of it, so N = -ln(1 - f) A / (pi E[r^2])
// discs give the expected share f.
void Renderer::build_hole_mask() {
  const int W = k_.width, H = k_.height;
  std::fill(hole_mask_.data(), hole_mask_.data() + hole_mask_.size(), uint8_t{0});
  const float f = std::min(opt_->depth_hole_fraction, 0.95f);
  const double r0 = std::max(4.0, 0.1 * std::min(W, H));
  const double area = (W + 2 * r0) * (H + 2 * r0);
  const double mean_r2 = r0 * r0 * (13.0 / 12.0);  // E[(r0 (0.5 + u))^2], u uniform in [0, 1)
  const int n = static_cast<int>(std::lround(-portable::log(1.0 - static_cast<double>(f)) * area /
                                             (3.141592653589793 * mean_r2)));
  const uint64_t key = mix64(noise_key_ ^ 0xB10BB10Bull);
  auto unit = [](uint64_t bits) {
    return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
  };
  for (int i = 0; i < n; ++i) {
    const uint64_t a = mix64(key + static_cast<uint64_t>(i) * 3u);
    const double cx = unit(a) * (W + 2 * r0) - r0;
    const double cy = unit(mix64(a + 1u)) * (H + 2 * r0) - r0;
    const double r = r0 * (0.5 + unit(mix64(a + 2u)));
    const int x0 = std::max(0, static_cast<int>(std::floor(cx - r)));
    const int x1 = std::min(W - 1, static_cast<int>(std::ceil(cx + r)));
    const int y0 = std::max(0, static_cast<int>(std::floor(cy - r)));
    const int y1 = std::min(H - 1, static_cast<int>(std::ceil(cy + r)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
        if (dx * dx + dy * dy < r * r) {
          hole_mask_[static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x)] = 1;
        }
      }
    }
  }
}

void Renderer::band_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->raster_band(y0, y1);
  r->shade_band(y0, y1, *r->out_);
}

void Renderer::depth_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->depth_band(y0, y1, *r->out_);
}

Status Renderer::render(const Eigen::Isometry3d& T_c2w, const RenderOptions& options,
                        float exposure, uint64_t noise_key, const FrameView& out,
                        Executor* executor, const Eigen::Isometry3d* sub_poses, int sub_count) {
  if (!scene_) return Status::kInvalidArgument;
  if (uses_effects(options) && !linear_) {
    if (!sub_ || sub_scale_ != options.supersample)
      return Status::kInvalidArgument;  // not prepared
    if (out.depth || out.face) {
      // Depth and face ids: the plain path at the mid-exposure pose, so they stay exact.
      RenderOptions plain = options;
      plain.motion_blur = 0.0f, plain.ao = false, plain.supersample = 1;
      FrameView dv = out;
      dv.rgb = nullptr;
      DEEPTAM_RETURN_IF_ERROR(render(T_c2w, plain, exposure, noise_key, dv, executor));
    }
    if (!out.rgb) return Status::kOk;
    SerialExecutor serial;
    Executor* ex = executor ? executor : &serial;
    return render_effects(T_c2w, options, exposure, noise_key, out, ex, sub_poses, sub_count);
  }
  opt_ = &options;
  out_ = &out;
  exposure_ = exposure;
  noise_key_ = noise_key;
  setup_frame(T_c2w);
  SerialExecutor serial;
  Executor* ex = executor ? executor : &serial;
  const int bands = (k_.height + kBandRows - 1) / kBandRows;
  ex->parallel_for(bands, &Renderer::band_task, this);
  if (out.depth && depth_is_post_processed(options)) {
    if (options.depth_hole_fraction > 0.0f) build_hole_mask();
    ex->parallel_for(bands, &Renderer::depth_task, this);
  }
  opt_ = nullptr;
  out_ = nullptr;
  return Status::kOk;
}

// Screen-space ambient occlusion (Alchemy-style, McGuire et al. 2011) from the z-buffer: 16
// samples on a disc of 0.25 m world radius around the pixel's 3D point; a neighbour above the
// tangent plane and within the radius occludes. A flat open surface gets exactly 1.
float Renderer::occlusion(int x, int y, float z, const FaceCam& fc) const {
  constexpr float kRadius = 0.25f, kBias = 0.05f, kStrength = 1.6f;
  constexpr int kDirs = 8;
  const int W = k_.width, H = k_.height;
  const float rx = ray_x_[static_cast<size_t>(x)], ry = ray_y_[static_cast<size_t>(y)];
  const float P[3] = {z * rx, z * ry, z};
  // Face normal towards the camera: the plane satisfies k . X = 1 with k = -n / dist.
  const float kn = std::sqrt(fc.kx * fc.kx + fc.ky * fc.ky + fc.kz * fc.kz);
  const float n[3] = {-fc.kx / kn, -fc.ky / kn, -fc.kz / kn};
  const float rpix = std::clamp(kRadius * static_cast<float>(k_.fx) / z, 2.0f, 64.0f);
  // Per-pixel rotation of the pattern (4x4 interleave) so the 16 samples do not band; the
  // directions are tabulated once (sin/cos per sample dominated the cost).
  struct Dirs {
    float c[16][kDirs], s[16][kDirs];
    Dirs() {
      for (int r = 0; r < 16; ++r)
        for (int d = 0; d < kDirs; ++d) {
          const double ang =
              6.283185307179586 * (r / (16.0 * kDirs) + d / static_cast<double>(kDirs));
          c[r][d] = static_cast<float>(portable::cos(ang));
          s[r][d] = static_cast<float>(portable::sin(ang));
        }
    }
  };
  static const Dirs dirs;
  const int rot = (x & 3) * 4 + (y & 3);
  float occ = 0.0f;
  int count = 0;
  for (int d = 0; d < kDirs; ++d) {
    const float cs = dirs.c[rot][d], sn = dirs.s[rot][d];
    for (int r = 0; r < 2; ++r) {
      const float rad = rpix * (r == 0 ? 0.4f : 1.0f);
      const int qx = x + static_cast<int>(std::lround(cs * rad)),
                qy = y + static_cast<int>(std::lround(sn * rad));
      ++count;
      if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
      const float iz =
          inv_z_[static_cast<size_t>(qy) * static_cast<size_t>(W) + static_cast<size_t>(qx)];
      if (!(iz > 0.0f)) continue;
      const float zq = 1.0f / iz;
      const float v[3] = {zq * ray_x_[static_cast<size_t>(qx)] - P[0],
                          zq * ray_y_[static_cast<size_t>(qy)] - P[1], zq - P[2]};
      const float d2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
      if (!(d2 > 1e-12f) || d2 >= kRadius * kRadius) continue;
      const float cosang = (n[0] * v[0] + n[1] * v[1] + n[2] * v[2]) / std::sqrt(d2);
      occ += std::max(0.0f, cosang - kBias) * (1.0f - d2 / (kRadius * kRadius));
    }
  }
  return std::clamp(1.0f - kStrength * occ / static_cast<float>(count), 0.0f, 1.0f);
}

void Renderer::raster_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->raster_band(y0, y1);
}

void Renderer::shade_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->shade_band(y0, y1, *r->out_);
}

// Pre-sensor colour of one pose into lin_ (child renderer). AO reads neighbours of other bands,
// so it rasterises the whole frame before shading.
Status Renderer::render_linear(const Eigen::Isometry3d& T_c2w, const RenderOptions& options,
                               Executor* ex) {
  static const FrameView kNone;
  opt_ = &options;
  out_ = &kNone;
  setup_frame(T_c2w);
  const int bands = (k_.height + kBandRows - 1) / kBandRows;
  if (options.ao) {
    ex->parallel_for(bands, &Renderer::raster_task, this);
    ex->parallel_for(bands, &Renderer::shade_task, this);
  } else {
    ex->parallel_for(bands, &Renderer::band_task, this);
  }
  opt_ = nullptr;
  out_ = nullptr;
  return Status::kOk;
}

// Adds the S x S samples of each pixel of the child's lin_ to acc_ (sums) and cov_ (counts).
void Renderer::accumulate_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->accumulate_band(*r->sub_, y0, y1);
}

void Renderer::accumulate_band(const Renderer& sub, int y0, int y1) {
  const int W = k_.width, S = sub_scale_, SW = sub.k_.width;
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x);
      double c[3] = {0, 0, 0};
      int n = 0;
      for (int sy = 0; sy < S; ++sy) {
        const float* l = &sub.lin_[3 * (static_cast<size_t>(y * S + sy) * static_cast<size_t>(SW) +
                                        static_cast<size_t>(x * S))];
        for (int sx = 0; sx < S; ++sx, l += 3) {
          if (l[0] < 0.0f) continue;
          c[0] += static_cast<double>(l[0]), c[1] += static_cast<double>(l[1]),
              c[2] += static_cast<double>(l[2]);
          ++n;
        }
      }
      acc_[3 * p] += c[0], acc_[3 * p + 1] += c[1], acc_[3 * p + 2] += c[2];
      cov_[p] += static_cast<float>(n);
    }
  }
}

void Renderer::finish_task(void* ctx, int task) {
  Renderer* r = static_cast<Renderer*>(ctx);
  const int y0 = task * kBandRows, y1 = std::min(r->k_.height, y0 + kBandRows);
  r->finish_band(y0, y1);
}

// Mean of the covered samples, then the sensor model once (noise is not averaged away).
void Renderer::finish_band(int y0, int y1) {
  const int W = k_.width;
  const Sensor sensor = make_sensor(*opt_, exposure_, k_.cx, k_.cy);
  uint8_t* rgb = out_->rgb;
  for (int y = y0; y < y1; ++y) {
    const float dy2 = static_cast<float>((y + 0.5 - k_.cy) * (y + 0.5 - k_.cy) * sensor.r2n);
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * static_cast<size_t>(W) + static_cast<size_t>(x);
      if (!(cov_[p] > 0.0f)) {
        rgb[3 * p] = rgb[3 * p + 1] = rgb[3 * p + 2] = 0;
        continue;
      }
      const double n = cov_[p];
      float col[3] = {static_cast<float>(acc_[3 * p] / n), static_cast<float>(acc_[3 * p + 1] / n),
                      static_cast<float>(acc_[3 * p + 2] / n)};
      apply_sensor(sensor, col, x, dy2, p, noise_key_);
      rgb[3 * p] = to_u8(col[0]);
      rgb[3 * p + 1] = to_u8(col[1]);
      rgb[3 * p + 2] = to_u8(col[2]);
    }
  }
}

Status Renderer::render_effects(const Eigen::Isometry3d& T_c2w, const RenderOptions& options,
                                float exposure, uint64_t noise_key, const FrameView& out,
                                Executor* ex, const Eigen::Isometry3d* sub_poses, int sub_count) {
  std::fill(acc_.data(), acc_.data() + acc_.size(), 0.0);
  std::fill(cov_.data(), cov_.data() + cov_.size(), 0.0f);
  const bool blur = options.motion_blur > 0.0f && sub_poses && sub_count > 0;
  const int count = blur ? sub_count : 1;
  for (int j = 0; j < count; ++j) {
    DEEPTAM_RETURN_IF_ERROR(sub_->render_linear(blur ? sub_poses[j] : T_c2w, options, ex));
    ex->parallel_for((k_.height + kBandRows - 1) / kBandRows, &Renderer::accumulate_task, this);
  }
  opt_ = &options;
  out_ = &out;
  exposure_ = exposure;
  noise_key_ = noise_key;
  ex->parallel_for((k_.height + kBandRows - 1) / kBandRows, &Renderer::finish_task, this);
  opt_ = nullptr;
  out_ = nullptr;
  return Status::kOk;
}

}  // namespace synthetic
}  // namespace deeptam
