// CPU renderer for Scene: z-buffered rasterisation of planar faces into a visibility buffer, then
// deferred shading per pixel (exact depth from the face plane, perspective-correct texture
// coordinates, trilinear mipmapping with a per-pixel LOD from the analytic UV derivatives,
// ambient + directional light) and optional sensor effects. Row bands are independent tasks, so
// the output is identical for any thread count.
#ifndef DEEPTAM_HOST_SYNTHETIC_RENDERER_H_
#define DEEPTAM_HOST_SYNTHETIC_RENDERER_H_

#include <cstdint>
#include <memory>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/synthetic/executor.h"
#include "host/synthetic/heap_array.h"
#include "host/synthetic/scene.h"

namespace deeptam {
namespace synthetic {

/// Pinhole intrinsics in pixels, docs/design.md 2.3 convention: pixel (x, y) has its centre at
/// continuous coordinates (x + 0.5, y + 0.5); cx = W/2 is the image centre.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
};

/// The networks' canonical intrinsics [0.89115971, 1.18821287, 0.5, 0.5] scaled to w x h
/// (320 x 240: fx = fy = 285.1711, cx = 160, cy = 120).
Intrinsics canonical_intrinsics(int width, int height);

/// Depth sensor models beyond the exact ground truth (docs/renderer.md, "Depth sensors"). Each
/// is applied per pixel from a counter-based hash of (frame noise key, pixel): the same bytes
/// for any thread count.
enum class DepthSensor : uint8_t {
  kExact = 0,        ///< the ground truth (depth_noise / depth_holes may still be set by hand)
  kStructuredLight,  ///< Kinect v1 / PrimeSense: depth_noise + depth_holes + near/far cut-off
  kTimeOfFlight,     ///< flying pixels at depth edges, holes on dark surfaces, a slight bias
  kActiveStereo,     ///< holes where the image has no texture, noise growing with z^2
};

/// "exact", "structured-light", "tof", "active-stereo".
const char* depth_sensor_name(DepthSensor s);
/// Parses a name; false when unknown.
bool parse_depth_sensor(const char* name, DepthSensor* out);

/// Rendering and sensor options. The defaults are the "default options" of the benchmark.
struct RenderOptions {
  bool mipmap = true;   ///< trilinear mipmapping; false = bilinear on level 0
  bool shading = true;  ///< ambient + directional light; false = albedo only
  // Colour sensor.
  float gain = 1.3f;         ///< exposure x gain (multiplied by the per-frame exposure)
  float vignetting = 0.25f;  ///< relative fall-off at the image corners (0 = none)
  float read_noise = 1.0f;   ///< std of additive noise, u8 units (0 = none)
  float shot_noise = 0.04f;  ///< signal-dependent noise: var += shot_noise * value (u8 units)
  // Depth sensor (off by default: depth is the exact ground truth).
  bool depth_noise = false;  ///< Kinect-like axial noise and disparity quantisation
  bool depth_holes = false;  ///< holes at depth edges, grazing angles, out of range, random
  float min_depth = 0.0f;    ///< depths below this become 0 (invalid); 0 = no limit
  float max_depth = 0.0f;    ///< depths above this become 0; 0 = no limit
  float near_plane = 0.01f;  ///< metres
  DepthSensor depth_sensor = DepthSensor::kExact;  ///< kTimeOfFlight / kActiveStereo models
  /// Share of the image lost to large blob-shaped dropouts (absorbing or saturated surfaces,
  /// sunlight), [0, 0.95]: random discs whose expected coverage is this share (a Boolean model).
  float depth_hole_fraction = 0.0f;
  /// Colour-depth misregistration: depth pixel (x, y) is the surface seen at (x + dx, y + dy).
  int depth_shift_x = 0, depth_shift_y = 0;
  // Optional effects, all off by default; with them off the output is the same bytes as without
  // them. Depth is never changed by them: it is rendered by the plain path at the centre pose.
  float motion_blur = 0.0f;  ///< exposure time as a fraction of the frame interval (0 = off)
  int blur_samples = 5;      ///< sub-frame renders averaged over the exposure (>= 2)
  bool ao = false;           ///< screen-space ambient occlusion (darkens the ambient term)
  int supersample = 1;       ///< S x S colour samples per pixel, box-filtered (1 = off, <= 4)
};

/// True when any optional effect is on (the accumulating colour path is used).
bool uses_effects(const RenderOptions& o);

/// True when depth is not the exact z-buffer (a sensor model, noise, holes, limits or shift).
bool depth_is_post_processed(const RenderOptions& o);

/// Sensor options all off, mipmapping on: geometry and texture only (tests, ground truth).
RenderOptions clean_render_options();

/// Caller-owned output of one frame, row-major, tightly packed. Any pointer may be null.
struct FrameView {
  uint8_t* rgb = nullptr;   ///< W*H*3, R G B
  float* depth = nullptr;   ///< W*H metres along the optical axis (z); 0 = no surface/invalid
  int32_t* face = nullptr;  ///< W*H visible face index, -1 = none (debugging and tests)
};

/// Renders frames of one scene at one set of intrinsics. prepare() allocates every buffer;
/// render() allocates nothing. One render() at a time per Renderer (it owns the scratch).
class Renderer {
 public:
  /// Sets scene and intrinsics and allocates scratch. The scene must outlive the renderer (or the
  /// next prepare). Returns kInvalidArgument for non-positive sizes or focal lengths.
  Status prepare(const Scene* scene, const Intrinsics& k);
  /// As above, and allocates the scratch of the optional effects `options` asks for (the
  /// supersampled buffers, colour accumulator). kInvalidArgument for out-of-range effects.
  Status prepare(const Scene* scene, const Intrinsics& k, const RenderOptions& options);

  /// Renders the camera-to-world pose T_c2w. `exposure` multiplies options.gain; `noise_key`
  /// seeds the per-pixel noise (hash of scene/frame), so noise is reproducible and independent
  /// of the thread split. `executor` may be null (serial).
  ///
  /// With optional effects on (uses_effects), prepare() must have been given options with the
  /// same supersample factor (else kInvalidArgument). Motion blur averages the colour of the
  /// `sub_count` camera poses `sub_poses` (the caller samples its trajectory over the
  /// exposure; null = no blur); depth and face ids are those of T_c2w, the mid-exposure pose.
  /// Sensor gain, vignetting and noise are applied once to the averaged colour.
  Status render(const Eigen::Isometry3d& T_c2w, const RenderOptions& options, float exposure,
                uint64_t noise_key, const FrameView& out, Executor* executor,
                const Eigen::Isometry3d* sub_poses = nullptr, int sub_count = 0);

  const Intrinsics& intrinsics() const { return k_; }

  /// Rows per task: fixed, so the split is the same for any executor.
  static constexpr int kBandRows = 8;

  /// Per-frame constants of one face, camera frame, float for the per-pixel path.
  struct FaceCam {
    float kx = 0, ky = 0, kz = 0;     ///< 1/z = k . (rx, ry, 1)
    float au[3] = {0, 0, 0}, bu = 0;  ///< u = z * au . ray + bu
    float av[3] = {0, 0, 0}, bv = 0;
    float colour[3] = {0, 0, 0};                         ///< tint x flat shading
    float axis_p[3] = {0, 0, 0}, axis_d[3] = {0, 0, 0};  ///< smooth faces: axis, camera frame
    float ambient_share = 0;  ///< ambient / (ambient + diffuse n.L), for AO
    const Texture* tex = nullptr;
    bool visible = false, smooth = false;
  };
  /// A projected, near-clipped triangle with its edge functions (pixel units, double).
  struct ScreenTri {
    double a[3], b[3], c[3];  ///< edge i: a x + b y + c >= 0 inside (ties: see raster_band)
    int xmin, xmax, ymin, ymax;
    int face;
  };

 private:
  void setup_frame(const Eigen::Isometry3d& T_c2w);
  void raster_band(int y0, int y1);
  void shade_band(int y0, int y1, const FrameView& out);
  void depth_band(int y0, int y1, const FrameView& out);
  static void band_task(void* ctx, int task);
  static void depth_task(void* ctx, int task);
  static void raster_task(void* ctx, int task);
  static void shade_task(void* ctx, int task);
  static void finish_task(void* ctx, int task);
  float occlusion(int x, int y, float z, const FaceCam& fc) const;
  float luminance(const FrameView& out, int x, int y) const;
  float tof_depth(int x, int y, float z, uint64_t h, const FrameView& out) const;
  float stereo_depth(int x, int y, float z, uint64_t h, const FrameView& out) const;
  void build_hole_mask();
  static void accumulate_task(void* ctx, int task);
  void accumulate_band(const Renderer& sub, int y0, int y1);
  void finish_band(int y0, int y1);
  Status render_linear(const Eigen::Isometry3d& T_c2w, const RenderOptions& options, Executor* ex);
  Status render_effects(const Eigen::Isometry3d& T_c2w, const RenderOptions& options,
                        float exposure, uint64_t noise_key, const FrameView& out, Executor* ex,
                        const Eigen::Isometry3d* sub_poses, int sub_count);

  const Scene* scene_ = nullptr;
  Intrinsics k_;
  HeapArray<FaceCam> face_cam_;
  HeapArray<ScreenTri> tris_;
  int tri_count_ = 0;
  HeapArray<float> ray_x_, ray_y_;  // (x + 0.5 - cx) / fx, (y + 0.5 - cy) / fy
  HeapArray<float> inv_z_;          // z-buffer: 1/z, 0 = empty
  HeapArray<int32_t> id_;           // visibility buffer
  HeapArray<uint8_t> hole_mask_;    // depth_hole_fraction: 1 = a blob dropout covers the pixel
  // Per-call state read by the band tasks.
  const RenderOptions* opt_ = nullptr;
  const FrameView* out_ = nullptr;
  float exposure_ = 1.0f;
  uint64_t noise_key_ = 0;
  Eigen::Vector3f light_cam_ = Eigen::Vector3f::Zero();
  // Optional effects. lin_ (W*H*3, pre-sensor colour; -1 in channel 0 = no surface) is written
  // instead of u8 when linear_ is set; the supersampled child renders at S x the intrinsics.
  bool linear_ = false;
  HeapArray<float> lin_;
  HeapArray<double> acc_;  // sum of weighted colour (double: exact for equal samples)
  HeapArray<float> cov_;   // covered fraction of each pixel
  std::unique_ptr<Renderer> sub_;
  int sub_scale_ = 0;  // S the child was prepared for (0 = none)
};

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_RENDERER_H_
