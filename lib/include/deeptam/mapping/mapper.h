// Mapper: keyframe depth from a buffer of frames (docs/design.md §8.1 state, §8.2
// compute_keyframe_depth, §7.3-7.5 networks). docs/mapping.md ("Mapper") describes the schedule,
// the precision paths and the arena figures.
//
//   const deeptam::ModelView nets[3] = {fb, nb, refine};            // any precision
//   deeptam::mapping::MapperOptions opt;                            // labels/resolution/frames
//   size_t bytes = 0;
//   DEEPTAM_RETURN_IF_ERROR(deeptam::mapping::Mapper::required_arena_bytes(
//       nets, deeptam::default_kernels(), deeptam::default_kernels().runnable, opt, &bytes));
//   deeptam::mapping::Mapper mapper;                  // one 64-byte aligned arena of `bytes`
//   DEEPTAM_RETURN_IF_ERROR(mapper.init(nets, deeptam::default_kernels(), {arena, bytes}, opt));
//   mapper.set_keyframe(key_rgb, world_to_key);
//   mapper.add_frame(rgb, world_to_frame);            // FIFO of at most opt.cost_volume.frames
//   mapper.compute_depth(3, inverse_depth);           // FB once, then 3 × (NB → refine)
//
// Poses are world-to-camera (§2.4). Images are u8 RGB interleaved H×W×3 at the configuration's
// input size (cost_volume.width × height, canonically resampled). Depth is inverse depth (m⁻¹) at
// the cost-volume (= network) size: the input size, or half of it at half resolution.
#ifndef DEEPTAM_MAPPING_MAPPER_H_
#define DEEPTAM_MAPPING_MAPPER_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/engine.h"
#include "deeptam/error.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/mapping/cost_volume.h"
#include "deeptam/model.h"
#include "deeptam/status.h"

namespace deeptam {
namespace mapping {

/// The three mapping networks, in the order Mapper takes them.
enum MapperNet : int32_t { kMapperFb = 0, kMapperNb = 1, kMapperRefine = 2, kMapperNets = 3 };

/// Narrow-band iterations of compute_depth() when the caller has no preference. The reference
/// runs 5 (§8.2); the paper reports convergence after about 3, which halves the cost.
constexpr int32_t kDefaultNarrowBandIterations = 3;
/// At most this many narrow-band iterations per call.
constexpr int32_t kMaxNarrowBandIterations = 16;
/// §8.1: the reference keeps at most 10 frames besides the keyframe.
constexpr int32_t kReferenceKeepFrames = 10;
/// FB output transform: D_fb = kFbDepthMin + kFbDepthRange·|tanh r| (§7.3).
constexpr float kFbDepthMin = 0.01f;
constexpr float kFbDepthRange = 2.49f;

struct MapperOptions {
  /// Labels N, resolution and frames (= the FIFO capacity, 1..kMaxCostVolumeFrames; the
  /// reference's 10 by default), and the input image size. `band` is ignored (each stage sets
  /// its own). The networks must have been built for labels N at cv_width() × cv_height().
  CostVolumeConfig cost_volume;
  geometry::NormalizedIntrinsics intrinsics = geometry::kCanonicalIntrinsics;
  /// Options of the three engines (ISA choice).
  EngineOptions engine;
  /// Only the fixed-band network (nets[0]); nets[1], nets[2] are not read and may be empty, and
  /// compute_depth() accepts 0 narrow-band iterations only. For a model whose narrow-band
  /// networks are not trained (yet), or the cheapest mapping.
  bool fixed_band_only = false;
};

/// The stage a DepthEstimator is asked for.
enum class DepthStage : uint8_t { kFixedBand = 0, kNarrowBand = 1, kRefine = 2 };

/// What one stage sees (cost-volume size h×w, planar float, valid during the call only).
struct DepthStageInputs {
  DepthStage stage = DepthStage::kFixedBand;
  int32_t iteration = 0;  ///< narrow-band iteration (0-based); 0 for the fixed band
  int32_t width = 0, height = 0, labels = 0;
  const float* key_image = nullptr;    ///< 3×h×w in [−0.5, 0.5]
  const float* cost = nullptr;         ///< aggregated C, N×h×w (§7.2)
  const float* label_depth = nullptr;  ///< label tensor Z, N×h×w (inverse depth)
  /// Narrow band: the current estimate D_prev (the band centre); refine: D_nb1. Null for FB.
  const float* depth = nullptr;
};

/// The seam in place of the three networks (tests, other depth estimators). Writes the stage's
/// inverse depth (h×w): D_fb, D_nb1 or the refined D. Must not allocate if the caller wants a
/// heap-free compute_depth().
class DepthEstimator {
 public:
  virtual ~DepthEstimator() = default;
  virtual Status estimate(const DepthStageInputs& inputs, float* inverse_depth) = 0;
};

/// Timings are not measured here (lib/ has no clock); counts only.
struct MapperStats {
  int32_t frames_used = 0;        ///< buffered frames the last compute_depth() aggregated
  int32_t nb_iterations = 0;      ///< narrow-band iterations it ran
  int32_t cost_volume_calls = 0;  ///< cost volumes it built (1 + N, + N for int8 refine)
  int64_t valid_pixels = 0;       ///< pixels with finite D > 0 in its result
};

/// The mapper of one camera. Not copyable or movable after init (engines point into it); not
/// thread safe. All memory lives in the caller's arena; set_keyframe(), add_frame() and
/// compute_depth() allocate nothing.
class Mapper {
 public:
  Mapper() = default;
  Mapper(const Mapper&) = delete;
  Mapper& operator=(const Mapper&) = delete;

  /// Arena bytes of init(nets, kernels, ...) when the engines may use `isa`. Pure. Validates
  /// the models first (kInvalidArgument, reason in *err: wrong role / arch, labels, resolution,
  /// input or output shape or dtype, for the model at nets[i]).
  static Status required_arena_bytes(const ModelView nets[kMapperNets], const KernelTable& kernels,
                                     IsaSet isa, const MapperOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);
  /// Arena bytes of init(estimator, ...) (no networks; the float cost-volume path).
  static Status required_arena_bytes(const MapperOptions& options, size_t* bytes,
                                     ErrorInfo* err = nullptr);

  /// Validates nets[kMapperFb], nets[kMapperNb], nets[kMapperRefine] (float32 or int8, f32 or
  /// s8 graph inputs and outputs) and builds one Engine each over `arena`. A float input gets
  /// the float reference cost volume (cost_volume_f32); an s8 input gets the fixed-point fast
  /// path written straight into the input tensor with its quantization (cost_volume_s8).
  /// The ModelViews are copied; their blobs and `kernels` must outlive the mapper.
  /// kInvalidArgument (message in last_error()), kMisaligned, kArenaTooSmall ("N missing";
  /// nothing written then).
  Status init(const ModelView nets[kMapperNets], const KernelTable& kernels, ByteSpan arena,
              const MapperOptions& options = {});
  /// As init() with `estimator` in place of the networks. `estimator` must outlive the mapper.
  Status init(DepthEstimator* estimator, ByteSpan arena, const MapperOptions& options = {});

  /// Copies `rgb` (u8 W×H×3) as the keyframe with its world-to-camera pose. Does NOT clear the
  /// frame buffer (§8.1, §12.24): frames of the previous keyframe stay until they age out.
  Status set_keyframe(const uint8_t* rgb, const geometry::Se3& world_to_key);
  /// Appends a frame to the FIFO; when full, the oldest is overwritten (§8.1).
  Status add_frame(const uint8_t* rgb, const geometry::Se3& world_to_frame);
  /// Empties the FIFO and forgets the keyframe (the reference's clear()).
  void clear();

  /// §8.2 over all buffered frames: D = 0.01 + 2.49·|tanh FB(I_K, C_fb)|, then
  /// `nb_iterations` times: C_nb around D, D_nb1 = soft-argmin of NB(I_K, C_nb), D =
  /// REFINE(I_K, D_nb1, C_nb) (refine after every NB step, §12.6). nb_iterations in
  /// [0, kMaxNarrowBandIterations]; 0 returns the FB estimate. `inverse_depth` (h×w at the
  /// cost-volume size) receives D; non-finite network values are passed on (the next stage's
  /// inputs see them as 0). kInvalidArgument without a keyframe, with an empty buffer, or for
  /// bad arguments; an engine / estimator error is passed on (message in last_error()).
  Status compute_depth(int32_t nb_iterations, float* inverse_depth);

  bool ready() const { return ready_; }
  bool has_keyframe() const { return has_keyframe_; }
  int32_t num_frames() const { return count_; }
  int32_t capacity() const { return options_.cost_volume.frames; }
  /// Pose of buffered frame i (0 = oldest).
  const geometry::Se3& frame_pose(int32_t i) const;
  /// Image of buffered frame i (0 = oldest), u8 W×H×3 in the arena.
  const uint8_t* frame_image(int32_t i) const;
  const geometry::Se3& keyframe_pose() const { return key_pose_; }
  const uint8_t* keyframe_image() const { return key_rgb_; }
  int32_t depth_width() const { return options_.cost_volume.cv_width(); }
  int32_t depth_height() const { return options_.cost_volume.cv_height(); }
  const MapperOptions& options() const { return options_; }
  const MapperStats& stats() const { return stats_; }
  const ErrorInfo& last_error() const { return error_; }
  /// Engine of net i (kMapperFb..kMapperRefine); nullptr with an estimator.
  const Engine* engine(int32_t net) const;

  /// Implementation details.
  struct Layout;
  struct NetIo;

 private:
  /// The engines' pool, which splits the cost volumes too (null with one thread).
  ThreadPool* cost_volume_pool() const {
    return options_.engine.threads > 1 ? options_.engine.pool : nullptr;
  }
  Status init_common(ByteSpan arena, const Layout& layout);
  Status build_cost_volume_f32(CostVolumeBand band, const float* base, int32_t n);
  Status run_fb(int32_t n);
  Status run_nb_iteration(int32_t iteration, int32_t n);
  Status run_engine(int32_t net, const ConstByteSpan* inputs, int32_t num_inputs);
  Status stage_estimator(DepthStage stage, int32_t iteration, const float* depth_in,
                         float* depth_out);

  MapperOptions options_;
  ModelView models_[kMapperNets];
  Engine engines_[kMapperNets];
  DepthEstimator* estimator_ = nullptr;
  uint8_t* arena_ = nullptr;
  // Arena regions (see mapper.cc for the layout).
  uint8_t* key_rgb_ = nullptr;
  uint8_t* frames_rgb_ = nullptr;  ///< capacity × W×H×3 ring
  uint8_t* key_small_ = nullptr;   ///< keyframe at the cost-volume size (half resolution)
  float* key_f32_ = nullptr;       ///< 3×h×w
  float* cost_f32_ = nullptr;      ///< N×h×w (float path / estimator)
  float* labels_f32_ = nullptr;    ///< N×h×w
  void* cv_scratch_ = nullptr;
  size_t cv_scratch_bytes_ = 0;
  void* net_input_ = nullptr;    ///< shared by fb_input / nb_input / refine_input
  void* dprev_input_ = nullptr;  ///< NB d_prev (f32 or s8)
  void* outputs_[kMapperNets][4] = {};
  float* depth_ = nullptr;    ///< current estimate D, h×w
  float* d_nb1_ = nullptr;    ///< h×w
  float* tmp_f32_ = nullptr;  ///< h×w (NB host soft-argmin, dequantized outputs)
  // Per-net I/O indices and quantization (prepared at init).
  int32_t in_index_[kMapperNets] = {-1, -1, -1};   ///< fb_input / nb_input / refine_input
  int32_t dprev_index_ = -1;                       ///< NB d_prev graph input, -1 if absent
  int32_t out_index_[kMapperNets] = {-1, -1, -1};  ///< s / D_nb1 (or L) / D_nb2
  int32_t nb_cost_output_ = -1;                    ///< NB learned cost L
  CostVolumeQuant cvq_[kMapperNets];
  bool s8_input_[kMapperNets] = {};
  // FIFO.
  geometry::Se3 key_pose_;
  geometry::Se3 poses_[kMaxCostVolumeFrames];
  int32_t head_ = 0;  ///< slot of the oldest frame
  int32_t count_ = 0;
  CostVolumeFrame cv_frames_[kMaxCostVolumeFrames];
  bool has_keyframe_ = false;
  bool ready_ = false;
  MapperStats stats_;
  ErrorInfo error_;
};

/// Checks that `model` is mapping network `net` for `config` (labels, network size = the cost
/// volume's with its height padded to a multiple of 16, config.net_width() × net_height() =
/// w × h): metadata role and arch mapping_fb / mapping_nb / mapping_refine, labels "<N>",
/// resolution "<w>x<h>", graph
/// input fb_input [1,h,w,3+N] / nb_input [1,h,w,3+N] (+ optional d_prev [1,h,w,1]) /
/// refine_input [1,h,w,4+N] (f32 or s8), outputs s [1,h,w,1] / D_nb1 [1,h,w,1] or L
/// [1,h,w,N] / [1,h,w,1] (f32 or s8). kInvalidArgument with a message in *err.
Status validate_mapping_model(const ModelView& model, MapperNet net, const CostVolumeConfig& config,
                              ErrorInfo* err);

/// Depth of the label with the smallest aggregated cost at each pixel (C N×h×w planar, Z the
/// label tensor); pixels whose costs are all 0 (no valid frame) get 0 (invalid). The argmin
/// oracle of the tests and a network-free baseline. Pure, no allocation.
void cost_volume_argmin_depth(const float* C, const float* Z, int32_t labels, int32_t pixels,
                              float* inverse_depth);

/// Soft-argmin D = base·Σ_l softmax(−L)_l·λ_l per pixel (L: h×w×N NHWC, λ the band's scales;
/// base null = 1). Float reference of the NB graph's kSoftArgmin, used when the NB model has no
/// D_nb1 output. Pure.
void soft_argmin_depth(const float* L, const CostVolumeConfig& config, const float* base,
                       int32_t pixels, float* inverse_depth);

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_MAPPING_MAPPER_H_
