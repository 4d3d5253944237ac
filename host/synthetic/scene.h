// Scenes of textured planar faces (room boxes, boxes, slabs, faceted cylinders), the texture
// library they draw from, and the random scene generator.
#ifndef DEEPTAM_HOST_SYNTHETIC_SCENE_H_
#define DEEPTAM_HOST_SYNTHETIC_SCENE_H_

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/synthetic/heap_array.h"
#include "host/synthetic/texture.h"

namespace deeptam {
namespace synthetic {

/// Textures shared by all scenes of a run: procedural ones (always) and photographs (optional).
/// Built once; read-only afterwards, so scenes and renderers on any thread may share it.
class TextureLibrary {
 public:
  /// Generates `count` procedural textures of `size` x `size` (power of two) from `seed`.
  void add_procedural(uint64_t seed, int count, int size);
  /// Loads every *.png / *.jpg / *.jpeg in `dir` (sorted by name, so the order is reproducible),
  /// resampled to power-of-two sizes of at most `max_size`. Returns kInvalidArgument if the folder
  /// cannot be read; unreadable files are skipped and counted in *skipped (may be null).
  Status add_folder(const char* dir, int max_size, int* loaded, int* skipped);
  /// Adds one texture from RGB8 pixels of any size (resampled to a power of two <= max_size).
  void add_rgb(const uint8_t* rgb, int w, int h, int max_size, bool photo);

  int size() const { return static_cast<int>(textures_.size()); }
  int photo_count() const { return photos_; }
  const Texture& get(int i) const { return textures_[static_cast<size_t>(i)]; }
  bool is_photo(int i) const { return is_photo_[static_cast<size_t>(i)] != 0; }

 private:
  SetupList<Texture> textures_;
  SetupList<uint8_t> is_photo_;
  int photos_ = 0;
};

/// How a face maps to a texture and how it is lit.
struct Material {
  int texture = 0;
  double texels_per_m = 256.0;
  double rotation = 0.0;  ///< of the (u, v) axes in the face plane, radians
  double offset_u = 0.0, offset_v = 0.0;
  float tint[3] = {1.0f, 1.0f, 1.0f};
};

/// One planar face: plane n.X = d (world, n unit and pointing to the visible side), an affine
/// texture map (u, v) = (su.X + ou, sv.X + ov) in level-0 texels, a texture and a colour factor.
struct Face {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d su = Eigen::Vector3d::Zero(), sv = Eigen::Vector3d::Zero();
  double ou = 0.0, ov = 0.0;
  int texture = 0;
  float tint[3] = {1.0f, 1.0f, 1.0f};
  /// Smooth (cylinder) faces compute their normal from the axis per pixel; flat faces use n.
  bool smooth = false;
  Eigen::Vector3d axis_point = Eigen::Vector3d::Zero(), axis_dir = Eigen::Vector3d::UnitZ();
};

/// A triangle of a face (world coordinates).
struct Triangle {
  Eigen::Vector3d v[3];
  int face = 0;
};

/// World-aligned bounding box, used to keep camera paths out of objects.
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p, double margin) const {
    return (p.array() > lo.array() - margin).all() && (p.array() < hi.array() + margin).all();
  }
};

/// A scene: faces, their triangles, lighting, and the free space for camera paths. World frame:
/// z up, floor at z = 0. Built at setup (allocates); rendering only reads it.
class Scene {
 public:
  explicit Scene(const TextureLibrary* textures) : textures_(textures) {}
  Scene(Scene&&) noexcept = default;

  /// Lighting: colour = albedo * tint * (ambient + diffuse * max(0, n.L)), L towards the light.
  void set_light(const Eigen::Vector3d& to_light, double ambient, double diffuse);

  /// Quad p0, p0+e1, p0+e1+e2, p0+e2 visible from the side of e1 x e2 (flip = other side).
  void add_quad(const Eigen::Vector3d& p0, const Eigen::Vector3d& e1, const Eigen::Vector3d& e2,
                const Material& m, bool flip = false);
  /// Box with centre c, orientation R (columns = box axes), half extents h. inside = a room: the
  /// faces are visible from within. Records the box's AABB as an obstacle unless inside.
  void add_box(const Eigen::Vector3d& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& h,
               const Material& side, const Material& top, bool inside = false);
  /// Closed cylinder: base centre b, unit axis a, radius r, height hgt, `segments` side facets.
  void add_cylinder(const Eigen::Vector3d& b, const Eigen::Vector3d& a, double r, double hgt,
                    int segments, const Material& side, const Material& cap);

  int face_count() const { return static_cast<int>(faces_.size()); }
  int triangle_count() const { return static_cast<int>(tris_.size()); }
  const Face& face(int i) const { return faces_[static_cast<size_t>(i)]; }
  const Triangle& triangle(int i) const { return tris_[static_cast<size_t>(i)]; }
  const TextureLibrary& textures() const { return *textures_; }
  const Eigen::Vector3d& to_light() const { return to_light_; }
  double ambient() const { return ambient_; }
  double diffuse() const { return diffuse_; }

  /// Free space: the room interior (minus margins) and the obstacle boxes.
  Aabb room;
  int obstacle_count() const { return static_cast<int>(obstacles_.size()); }
  const Aabb& obstacle(int i) const { return obstacles_[static_cast<size_t>(i)]; }
  void add_obstacle(const Aabb& b) { obstacles_.push_back(b); }
  /// True when p is inside the room by `margin` and outside every obstacle by `margin`.
  bool is_free(const Eigen::Vector3d& p, double margin) const;

 private:
  int add_face(const Face& f);
  void add_polygon_fan(const Eigen::Vector3d* pts, int n, int face);

  const TextureLibrary* textures_;
  SetupList<Face> faces_;
  SetupList<Triangle> tris_;
  SetupList<Aabb> obstacles_;
  Eigen::Vector3d to_light_ = Eigen::Vector3d(0.3, 0.2, 0.93).normalized();
  double ambient_ = 0.45, diffuse_ = 0.55;
};

/// Parameters of the random scene generator.
struct SceneParams {
  double room_min[3] = {3.0, 3.0, 2.4};  ///< room size range, metres (x, y, z)
  double room_max[3] = {8.0, 10.0, 3.4};
  int clutter_min = 8, clutter_max = 28;  ///< number of furniture-like objects
  double photo_probability = 0.5;  ///< chance a material uses a photo when the library has some
};

/// Builds a random furnished room from `seed` into *scene (which must be empty). Deterministic.
void generate_scene(uint64_t seed, const SceneParams& params, Scene* scene);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_SCENE_H_
