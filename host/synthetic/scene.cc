// Scene construction and the random room generator (setup time only).
#include "host/synthetic/scene.h"

#include <dirent.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "host/io/image_io.h"
#include "host/synthetic/portable_math.h"
#include "host/synthetic/rng.h"
#include "host/synthetic/rotation.h"

namespace deeptam {
namespace synthetic {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// ---- TextureLibrary ---------------------------------------------------------------------------

void TextureLibrary::add_procedural(uint64_t seed, int count, int size) {
  HeapArray<uint8_t> rgb(static_cast<size_t>(size) * static_cast<size_t>(size) * 3);
  const int kinds = static_cast<int>(ProceduralKind::kCount);
  for (int i = 0; i < count; ++i) {
    const auto kind = static_cast<ProceduralKind>(i % kinds);
    generate_procedural(kind, hash3(seed, 0x7E57u, static_cast<uint64_t>(i)), size, rgb.data());
    textures_.emplace_back().build(rgb.data(), size, size);
    is_photo_.push_back(0);
  }
}

namespace {

int floor_pow2(int v) {
  int p = 1;
  while (p * 2 <= v) p *= 2;
  return p;
}

bool has_image_ext(const char* name) {
  const char* dot = std::strrchr(name, '.');
  if (!dot) return false;
  char ext[8] = {0};
  for (int i = 0; i < 7 && dot[i + 1]; ++i) ext[i] = static_cast<char>(std::tolower(dot[i + 1]));
  return !std::strcmp(ext, "png") || !std::strcmp(ext, "jpg") || !std::strcmp(ext, "jpeg");
}

}  // namespace

void TextureLibrary::add_rgb(const uint8_t* rgb, int w, int h, int max_size, bool photo) {
  const int tw = std::min(max_size, floor_pow2(std::max(w, 1)));
  const int th = std::min(max_size, floor_pow2(std::max(h, 1)));
  HeapArray<uint8_t> res(static_cast<size_t>(tw) * static_cast<size_t>(th) * 3);
  resample_rgb(rgb, w, h, res.data(), tw, th);
  textures_.emplace_back().build(res.data(), tw, th);
  is_photo_.push_back(photo ? 1 : 0);
  if (photo) ++photos_;
}

Status TextureLibrary::add_folder(const char* dir, int max_size, int* loaded, int* skipped) {
  DIR* d = opendir(dir);
  if (!d) return Status::kInvalidArgument;
  SetupList<std::string> names;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] != '.' && has_image_ext(e->d_name)) names.push_back(e->d_name);
  }
  closedir(d);
  std::sort(names.data(), names.data() + names.size());
  int ok = 0, bad = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string path = std::string(dir) + "/" + names[i];
    HeapArray<uint8_t> rgb;
    int w = 0, h = 0;
    if (read_image_rgb8(path.c_str(), &rgb, &w, &h) != Status::kOk || w < 8 || h < 8) {
      ++bad;
      continue;
    }
    add_rgb(rgb.data(), w, h, max_size, true);
    ++ok;
  }
  if (loaded) *loaded = ok;
  if (skipped) *skipped = bad;
  return Status::kOk;
}

// ---- Scene ------------------------------------------------------------------------------------

void Scene::set_light(const Vector3d& to_light, double ambient, double diffuse) {
  to_light_ = to_light.normalized();
  ambient_ = ambient;
  diffuse_ = diffuse;
}

int Scene::add_face(const Face& f) {
  faces_.push_back(f);
  return static_cast<int>(faces_.size()) - 1;
}

void Scene::add_polygon_fan(const Vector3d* pts, int n, int face) {
  for (int i = 1; i + 1 < n; ++i) {
    Triangle t;
    t.v[0] = pts[0];
    t.v[1] = pts[i];
    t.v[2] = pts[i + 1];
    t.face = face;
    tris_.push_back(t);
  }
}

namespace {

// Planar texture map with origin p0 and in-plane unit axes a1, a2, rotated/offset by the material.
void set_planar_map(const Vector3d& p0, const Vector3d& a1, const Vector3d& a2, const Material& m,
                    Face* f) {
  const double c = portable::cos(m.rotation), s = portable::sin(m.rotation);
  const Vector3d eu = (c * a1 + s * a2) * m.texels_per_m;
  const Vector3d ev = (-s * a1 + c * a2) * m.texels_per_m;
  f->su = eu;
  f->sv = ev;
  f->ou = m.offset_u - eu.dot(p0);
  f->ov = m.offset_v - ev.dot(p0);
}

Face face_from(const Material& m) {
  Face f;
  f.texture = m.texture;
  for (int k = 0; k < 3; ++k) f.tint[k] = m.tint[k];
  return f;
}

}  // namespace

void Scene::add_quad(const Vector3d& p0, const Vector3d& e1, const Vector3d& e2, const Material& m,
                     bool flip) {
  Face f = face_from(m);
  Vector3d n = e1.cross(e2).normalized();
  if (flip) n = -n;
  f.n = n;
  f.d = n.dot(p0);
  set_planar_map(p0, e1.normalized(), (e2 - e2.dot(e1.normalized()) * e1.normalized()).normalized(),
                 m, &f);
  const int id = add_face(f);
  const Vector3d pts[4] = {p0, p0 + e1, p0 + e1 + e2, p0 + e2};
  add_polygon_fan(pts, 4, id);
}

void Scene::add_box(const Vector3d& c, const Matrix3d& R, const Vector3d& h, const Material& side,
                    const Material& top, bool inside) {
  const Vector3d ax = R.col(0) * h.x(), ay = R.col(1) * h.y(), az = R.col(2) * h.z();
  const Vector3d o = c - ax - ay - az;  // corner (-,-,-)
  // Each quad's e1 x e2 points outwards; `inside` flips them for rooms.
  add_quad(o, 2 * ay, 2 * ax, top, inside);            // -z (bottom)
  add_quad(o + 2 * az, 2 * ax, 2 * ay, top, inside);   // +z (top)
  add_quad(o, 2 * ax, 2 * az, side, inside);           // -y
  add_quad(o + 2 * ay, 2 * az, 2 * ax, side, inside);  // +y
  add_quad(o, 2 * az, 2 * ay, side, inside);           // -x
  add_quad(o + 2 * ax, 2 * ay, 2 * az, side, inside);  // +x
  if (!inside) {
    Aabb b;
    const Vector3d ext = ax.cwiseAbs() + ay.cwiseAbs() + az.cwiseAbs();
    b.lo = c - ext;
    b.hi = c + ext;
    obstacles_.push_back(b);
  }
}

void Scene::add_cylinder(const Vector3d& b, const Vector3d& a_in, double r, double hgt,
                         int segments, const Material& side, const Material& cap) {
  const Vector3d a = a_in.normalized();
  const Vector3d t0 =
      (std::fabs(a.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX()).cross(a).normalized();
  const Vector3d t1 = a.cross(t0);
  const int n = std::clamp(segments, 3, 128);
  HeapArray<Vector3d> ring(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double ang = 2.0 * M_PI * i / n;
    ring[static_cast<size_t>(i)] = r * (portable::cos(ang) * t0 + portable::sin(ang) * t1);
  }
  const double arc = 2.0 * M_PI * r / n;
  for (int i = 0; i < n; ++i) {
    const Vector3d& q0 = ring[static_cast<size_t>(i)];
    const Vector3d& q1 = ring[static_cast<size_t>((i + 1) % n)];
    Face f = face_from(side);
    const Vector3d chord = q1 - q0;
    f.n = chord.cross(a).normalized();
    if (f.n.dot(q0 + q1) < 0) f.n = -f.n;
    const Vector3d p0 = b + q0;
    f.d = f.n.dot(p0);
    // u runs along the chord at arc-length speed, so the texture wraps continuously around.
    const Vector3d cu = chord.normalized() * (arc / chord.norm());
    const double c = portable::cos(side.rotation), s = portable::sin(side.rotation);
    const Vector3d eu = (c * cu + s * a) * side.texels_per_m;
    const Vector3d ev = (-s * cu + c * a) * side.texels_per_m;
    const double u0 = (c * arc * i) * side.texels_per_m, v0 = (-s * arc * i) * side.texels_per_m;
    f.su = eu;
    f.sv = ev;
    f.ou = side.offset_u + u0 - eu.dot(p0);
    f.ov = side.offset_v + v0 - ev.dot(p0);
    f.smooth = true;
    f.axis_point = b;
    f.axis_dir = a;
    const int id = add_face(f);
    const Vector3d pts[4] = {p0, b + q1, b + q1 + hgt * a, p0 + hgt * a};
    add_polygon_fan(pts, 4, id);
  }
  for (int end = 0; end < 2; ++end) {
    Face f = face_from(cap);
    f.n = end ? a : -a;
    const Vector3d centre = b + (end ? hgt : 0.0) * a;
    f.d = f.n.dot(centre);
    set_planar_map(centre, t0, t1, cap, &f);
    const int id = add_face(f);
    HeapArray<Vector3d> pts(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) pts[static_cast<size_t>(i)] = centre + ring[static_cast<size_t>(i)];
    add_polygon_fan(pts.data(), n, id);
  }
  Aabb box;
  const Vector3d top = b + hgt * a;
  const Vector3d ext(r * std::sqrt(std::max(0.0, 1 - a.x() * a.x())),
                     r * std::sqrt(std::max(0.0, 1 - a.y() * a.y())),
                     r * std::sqrt(std::max(0.0, 1 - a.z() * a.z())));
  box.lo = b.cwiseMin(top) - ext;
  box.hi = b.cwiseMax(top) + ext;
  obstacles_.push_back(box);
}

bool Scene::is_free(const Vector3d& p, double margin) const {
  if (!room.contains(p, -margin)) return false;
  for (size_t i = 0; i < obstacles_.size(); ++i)
    if (obstacles_[i].contains(p, margin)) return false;
  return true;
}

// ---- Random scene generator -------------------------------------------------------------------

namespace {

class SceneBuilder {
 public:
  SceneBuilder(uint64_t seed, const SceneParams& p, Scene* s)
      : rng_(seed, 0x5CE7Eu), p_(p), s_(s), lib_(s->textures()) {}

  // `period` in metres: one texture repeat. kinds: preferred procedural kinds (bitmask).
  Material material(double period_lo, double period_hi, uint32_t kinds, bool allow_photo = true) {
    Material m;
    const int n = lib_.size();
    const int photos = lib_.photo_count();
    const bool photo = allow_photo && photos > 0 && rng_.chance(p_.photo_probability);
    int tex = 0;
    for (int tries = 0; tries < 64; ++tries) {
      tex = rng_.below(std::max(n, 1));
      if (n == 0) break;
      if (lib_.is_photo(tex) != photo) continue;
      if (!photo && !(kinds & (1u << (tex % static_cast<int>(ProceduralKind::kCount))))) continue;
      break;
    }
    m.texture = tex;
    const double period =
        portable::exp(rng_.uniform(portable::log(period_lo), portable::log(period_hi)));
    const int tw = n ? lib_.get(tex).width() : 256;
    m.texels_per_m = tw / period;
    m.rotation = rng_.chance(0.6) ? 0.0 : rng_.uniform(0, 2 * M_PI);
    m.offset_u = rng_.uniform(0, 4096);
    m.offset_v = rng_.uniform(0, 4096);
    // Photos keep their colours; procedural textures get a mild tint.
    const double jit = photo ? 0.05 : 0.25;
    for (float& t : m.tint) t = static_cast<float>(1.0 + jit * (2 * rng_.uniform() - 1));
    return m;
  }

  void build() {
    const double sx = rng_.uniform(p_.room_min[0], p_.room_max[0]);
    const double sy = rng_.uniform(p_.room_min[1], p_.room_max[1]);
    const double sz = rng_.uniform(p_.room_min[2], p_.room_max[2]);
    size_ = Vector3d(sx, sy, sz);
    const double elev = rng_.uniform(0.5, 1.4), az = rng_.uniform(0, 2 * M_PI);
    const double ambient = rng_.uniform(0.3, 0.6);
    s_->set_light(Vector3d(portable::cos(elev) * portable::cos(az),
                           portable::cos(elev) * portable::sin(az), portable::sin(elev)),
                  ambient, rng_.uniform(0.8, 1.2) * (1.0 - ambient));
    constexpr uint32_t kAll = 0x1FF;
    auto bit = [](ProceduralKind k) { return 1u << static_cast<int>(k); };
    const uint32_t floor_kinds = bit(ProceduralKind::kWood) | bit(ProceduralKind::kTiles) |
                                 bit(ProceduralKind::kChecker) | bit(ProceduralKind::kNoise);
    const uint32_t wall_kinds = bit(ProceduralKind::kNoise) | bit(ProceduralKind::kStripes) |
                                bit(ProceduralKind::kGradient) | bit(ProceduralKind::kBrick) |
                                bit(ProceduralKind::kTiles) | bit(ProceduralKind::kDots);
    const Material floor = material(0.4, 3.0, floor_kinds);
    const Material ceiling =
        material(1.0, 4.0, bit(ProceduralKind::kNoise) | bit(ProceduralKind::kTiles));
    // Walls: one or two materials.
    const Material wall_a = material(0.5, 4.0, wall_kinds);
    const Material wall_b = rng_.chance(0.5) ? material(0.5, 4.0, wall_kinds) : wall_a;
    s_->add_quad(Vector3d(0, 0, 0), Vector3d(sx, 0, 0), Vector3d(0, sy, 0), floor);
    s_->add_quad(Vector3d(0, 0, sz), Vector3d(0, sy, 0), Vector3d(sx, 0, 0), ceiling);
    s_->add_quad(Vector3d(0, 0, 0), Vector3d(0, 0, sz), Vector3d(sx, 0, 0), wall_a);   // y = 0
    s_->add_quad(Vector3d(0, sy, 0), Vector3d(sx, 0, 0), Vector3d(0, 0, sz), wall_a);  // y = sy
    s_->add_quad(Vector3d(0, 0, 0), Vector3d(0, sy, 0), Vector3d(0, 0, sz), wall_b);   // x = 0
    s_->add_quad(Vector3d(sx, 0, 0), Vector3d(0, 0, sz), Vector3d(0, sy, 0), wall_b);  // x = sx
    s_->room.lo = Vector3d::Zero();
    s_->room.hi = size_;

    const int n = rng_.range(p_.clutter_min, p_.clutter_max);
    for (int i = 0; i < n; ++i) {
      const double r = rng_.uniform();
      if (r < 0.28)
        cabinet(kAll);
      else if (r < 0.45)
        table(kAll);
      else if (r < 0.60)
        pillar(kAll);
      else if (r < 0.75)
        poster();
      else if (r < 0.85)
        rug(floor_kinds);
      else if (r < 0.93)
        tilted_box(kAll);
      else
        lying_cylinder(kAll);
    }
  }

 private:
  // A random floor position at least `m` from the walls.
  bool floor_spot(double m, double* x, double* y) {
    if (size_.x() <= 2 * m || size_.y() <= 2 * m) return false;
    *x = rng_.uniform(m, size_.x() - m);
    *y = rng_.uniform(m, size_.y() - m);
    return true;
  }
  static Matrix3d yaw(double a) { return rotation_about(a, Vector3d::UnitZ()); }

  void cabinet(uint32_t kinds) {
    const double hz = rng_.uniform(0.15, 1.0);
    const double hy = rng_.uniform(0.15, 0.5);
    const double hx = rng_.uniform(0.15, 0.8);
    const Vector3d h(hx, hy, hz);
    double x, y;
    if (!floor_spot(0.3, &x, &y)) return;
    const double a = rng_.chance(0.5) ? rng_.range(0, 3) * M_PI / 2 : rng_.uniform(0, 2 * M_PI);
    const Material side = material(0.3, 2.0, kinds),
                   top = rng_.chance(0.5) ? side : material(0.3, 2.0, kinds);
    s_->add_box(Vector3d(x, y, h.z()), yaw(a), h, side, top);
    // Sometimes something on top.
    if (rng_.chance(0.35)) small_object(Vector3d(x, y, 2 * h.z()), std::min(h.x(), h.y()), kinds);
  }

  void table(uint32_t kinds) {
    const double hx = rng_.uniform(0.3, 0.9), hy = rng_.uniform(0.25, 0.5);
    const double height = rng_.uniform(0.45, 0.8), thick = rng_.uniform(0.015, 0.03);
    double x, y;
    if (!floor_spot(std::max(hx, hy) + 0.1, &x, &y)) return;
    const Matrix3d R = yaw(rng_.uniform(0, 2 * M_PI));
    const Material top = material(0.5, 2.0, kinds), leg = material(0.5, 2.0, kinds);
    s_->add_box(Vector3d(x, y, height - thick), R, Vector3d(hx, hy, thick), top, top);
    const double lw = rng_.uniform(0.015, 0.04);
    const bool round_legs = rng_.chance(0.4);
    for (int k = 0; k < 4; ++k) {
      const double ox = (k & 1 ? 1 : -1) * (hx - 2 * lw), oy = (k & 2 ? 1 : -1) * (hy - 2 * lw);
      const Vector3d c = Vector3d(x, y, 0) + R * Vector3d(ox, oy, 0);
      const double lh = height - 2 * thick;
      if (round_legs) {
        s_->add_cylinder(c, Vector3d::UnitZ(), lw, lh, 10, leg, leg);
      } else {
        s_->add_box(c + Vector3d(0, 0, lh / 2), R, Vector3d(lw, lw, lh / 2), leg, leg);
      }
    }
    const int items = rng_.range(0, 3);
    for (int k = 0; k < items; ++k) {
      const double v = rng_.uniform(-0.6, 0.6);
      const double u = rng_.uniform(-0.6, 0.6);
      const Vector3d p = Vector3d(x, y, height) + R * Vector3d(u * hx, v * hy, 0);
      small_object(p, 0.5 * std::min(hx, hy), kinds);
    }
  }

  void small_object(const Vector3d& base, double max_half, uint32_t kinds) {
    const double s = rng_.uniform(0.04, std::max(0.05, std::min(0.25, max_half)));
    const Material m = material(0.1, 0.6, kinds);
    if (rng_.chance(0.5)) {
      const double hz = rng_.uniform(0.3, 1.5) * s;
      const double hy = rng_.uniform(0.5, 1.0) * s;
      const Vector3d h(s, hy, hz);
      s_->add_box(base + Vector3d(0, 0, h.z()), yaw(rng_.uniform(0, 2 * M_PI)), h, m, m);
    } else {
      const Material cap = material(0.1, 0.6, kinds);
      const double height = rng_.uniform(0.5, 3.0) * s;
      s_->add_cylinder(base, Vector3d::UnitZ(), s * 0.6, height, 20, m, cap);
    }
  }

  void pillar(uint32_t kinds) {
    const double r = rng_.uniform(0.05, 0.4);
    double x, y;
    if (!floor_spot(r + 0.1, &x, &y)) return;
    const double h = rng_.chance(0.3) ? size_.z() : rng_.uniform(0.3, std::min(2.2, size_.z()));
    const int seg = std::clamp(static_cast<int>(r * 120), 12, 48);
    const Material cap = material(0.3, 2.0, kinds);
    const Material side = material(0.3, 2.0, kinds);
    s_->add_cylinder(Vector3d(x, y, 0), Vector3d::UnitZ(), r, h, seg, side, cap);
  }

  void lying_cylinder(uint32_t kinds) {
    const double r = rng_.uniform(0.05, 0.3), len = rng_.uniform(0.3, 1.5);
    double x, y;
    if (!floor_spot(len / 2 + 0.1, &x, &y)) return;
    const double a = rng_.uniform(0, 2 * M_PI);
    const Vector3d dir(portable::cos(a), portable::sin(a), 0);
    const int seg = std::clamp(static_cast<int>(r * 120), 12, 48);
    const Material cap = material(0.3, 2.0, kinds);
    const Material side = material(0.3, 2.0, kinds);
    s_->add_cylinder(Vector3d(x, y, r) - 0.5 * len * dir, dir, r, len, seg, side, cap);
  }

  void poster() {
    // A thin slab on a wall: pictures, notices, book shelves (text), whiteboards.
    const int wall = rng_.below(4);
    const double w = rng_.uniform(0.2, 1.5), h = rng_.uniform(0.2, 1.2),
                 t = rng_.uniform(0.005, 0.04);
    const double along = wall < 2 ? size_.x() : size_.y();
    if (along < w + 0.2) return;
    const double pos = rng_.uniform(w / 2 + 0.05, along - w / 2 - 0.05);
    const double z = rng_.uniform(h / 2 + 0.3, std::max(h / 2 + 0.31, size_.z() - h / 2 - 0.1));
    Vector3d c;
    Matrix3d R = Matrix3d::Identity();
    switch (wall) {
      case 0:
        c = Vector3d(pos, t, z);
        break;
      case 1:
        c = Vector3d(pos, size_.y() - t, z);
        break;
      case 2:
        c = Vector3d(t, pos, z);
        R = yaw(M_PI / 2);
        break;
      default:
        c = Vector3d(size_.x() - t, pos, z);
        R = yaw(M_PI / 2);
        break;
    }
    auto bit = [](ProceduralKind k) { return 1u << static_cast<int>(k); };
    Material face = material(
        std::max(w, h), std::max(w, h) * 1.5,
        bit(ProceduralKind::kText) | bit(ProceduralKind::kDots) | bit(ProceduralKind::kStripes));
    face.rotation = 0;
    const Material edge = material(0.2, 1.0, 0x1FF, false);
    // Box axes: x along the wall, y into the room, z up. The face towards the room is a side face.
    s_->add_box(c, R, Vector3d(w / 2, t, h / 2), face, edge);
  }

  void rug(uint32_t kinds) {
    double x, y;
    const double hx = rng_.uniform(0.3, 1.2), hy = rng_.uniform(0.3, 1.0);
    if (!floor_spot(0.3, &x, &y)) return;
    const double t = 0.004;
    const Material m = material(0.5, 2.0, kinds);
    s_->add_box(Vector3d(x, y, t), yaw(rng_.uniform(0, 2 * M_PI)), Vector3d(hx, hy, t), m, m);
  }

  void tilted_box(uint32_t kinds) {
    const double hz = rng_.uniform(0.08, 0.5);
    const double hy = rng_.uniform(0.08, 0.5);
    const double hx = rng_.uniform(0.08, 0.5);
    const Vector3d h(hx, hy, hz);
    double x, y;
    if (!floor_spot(0.6, &x, &y)) return;
    const double qz = rng_.gauss();
    const double qy = rng_.gauss();
    const double qx = rng_.gauss();
    const double qw = rng_.gauss();
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    const Matrix3d R = q.normalized().toRotationMatrix();
    const double ext = (R * h).cwiseAbs().maxCoeff();
    const Vector3d e = R.cwiseAbs() * h;  // world half extents
    (void)ext;
    const double z =
        rng_.chance(0.5) ? e.z() : rng_.uniform(e.z(), std::max(e.z(), size_.z() - e.z() - 0.2));
    const Material m = material(0.2, 1.5, kinds);
    s_->add_box(Vector3d(x, y, z), R, h, m, m);
  }

  Pcg32 rng_;
  const SceneParams& p_;
  Scene* s_;
  const TextureLibrary& lib_;
  Vector3d size_ = Vector3d::Ones();
};

}  // namespace

void generate_scene(uint64_t seed, const SceneParams& params, Scene* scene) {
  SceneBuilder(seed, params, scene).build();
}

}  // namespace synthetic
}  // namespace deeptam
