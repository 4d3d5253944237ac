// Plane-sweep cost volumes of the DeepTAM mapper (docs/design.md §7.1 per frame, §7.2
// aggregation over frames), for every reduced configuration: labels N (32 / 16 / 8, any N in
// [2, kMaxCostVolumeLabels]), fixed or narrow band, full or half
// resolution, 1..kMaxCostVolumeFrames frames besides the keyframe. docs/mapping.md describes both
// paths and their numbers.
//
// Two implementations:
//  * float32 reference (`*_f32`): §7.1 literally, one geometry::depth_to_flow and one
//    geometry::warp_bilinear per label, outputs ρ (N×h×w), conf (h×w), Z (N×h×w), and the
//    confidence-weighted aggregation C (N×h×w), planar (the reference's NCHW without batch).
//  * fixed-point fast path (`cost_volume_s8`): integer bilinear sampling of u8 images, exact
//    integer costs, a Q30 confidence from a table of (1 − exp(−10Δ²))/Δ², 64-bit integer
//    aggregation, and the normative requantization (lib/kernels/requant.h) straight into the int8
//    NHWC network input (fb_input / nb_input / refine_input). No float cost volume exists in
//    between. It streams the image row by row, so its scratch does not grow with the image height.
//
// Conventions: images are RGB; u8 interleaved H×W×3 (the camera / resampler output), or float
// planar 3×H×W in [−0.5, 0.5] (v = u8/255 − 0.5). Depth and labels are inverse depth (m⁻¹).
// (R, t) maps keyframe camera coordinates to frame camera coordinates (X_f = R·X_k + t; use
// cost_volume_frame_pose()). Intrinsics are normalized, so the same 4-vector serves both
// resolutions. Nothing here allocates; scratch comes from the caller, its size from the
// matching *_scratch_bytes() query (64-byte aligned scratch is required). Functions are thread
// safe for disjoint outputs and scratch. Errors: kInvalidArgument (bad configuration, null
// pointer, scratch too small, tensor of the wrong shape or type), kMisaligned (scratch not
// 64-byte aligned).
#ifndef DEEPTAM_MAPPING_COST_VOLUME_H_
#define DEEPTAM_MAPPING_COST_VOLUME_H_

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "deeptam/engine.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/isa.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"

namespace deeptam {
namespace mapping {

/// Label range: fixed band B ≡ 1, λ = linspace(0.01, 2.5, N); narrow band B = D_prev,
/// λ = linspace(0.8, 1.2, N).
enum class CostVolumeBand : uint8_t { kFixed = 0, kNarrow = 1 };
/// Full: the cost volume (and the network) at the input size; half: on 2×2 box-downsampled
/// images (downsample2_rgb_u8), the network then runs at half size too.
enum class CostVolumeResolution : uint8_t { kFull = 0, kHalf = 1 };

constexpr int32_t kMaxCostVolumeLabels = 64;
constexpr int32_t kMaxCostVolumeFrames = 16;

/// One cost-volume configuration. Defaults: the original DeepTAM (32 labels, fixed band, full
/// 320×240, up to 10 frames).
struct CostVolumeConfig {
  int32_t labels = 32;  ///< N, 2..kMaxCostVolumeLabels
  CostVolumeBand band = CostVolumeBand::kFixed;
  CostVolumeResolution resolution = CostVolumeResolution::kFull;
  int32_t frames = 10;  ///< most frames (keyframe excluded) one call aggregates, 1..16
  int32_t width = geometry::kCanonicalWidth;  ///< input image size (before any downsampling)
  int32_t height = geometry::kCanonicalHeight;

  /// Size of the cost volume (and of the network input): the input size, or half of it.
  int32_t cv_width() const { return resolution == CostVolumeResolution::kHalf ? width / 2 : width; }
  int32_t cv_height() const {
    return resolution == CostVolumeResolution::kHalf ? height / 2 : height;
  }
  /// Size the mapping networks are built for: the cost-volume size rounded up to a multiple of
  /// kMappingNetAlign (their encoders need it, docs/design.md §2.1). 320×240 → 320×240,
  /// half 160×120 → 160×128: the Mapper writes the 120 rows into the top of the input and
  /// pads the rest with real 0 (docs/mapping.md "Half resolution at 320×240").
  int32_t net_width() const;
  int32_t net_height() const;
};

/// The mapping networks' spatial alignment (four stride-2 stages).
constexpr int32_t kMappingNetAlign = 16;
inline int32_t CostVolumeConfig::net_width() const {
  return (cv_width() + kMappingNetAlign - 1) / kMappingNetAlign * kMappingNetAlign;
}
inline int32_t CostVolumeConfig::net_height() const {
  return (cv_height() + kMappingNetAlign - 1) / kMappingNetAlign * kMappingNetAlign;
}

/// kOk when the configuration is usable: labels in [2, 64], frames in [1, 16], cost-volume
/// size at least 1×1 (half resolution: even input sizes), else kInvalidArgument.
Status validate_cost_volume_config(const CostVolumeConfig& config);

/// λ_l of the configuration's band, as numpy.linspace(start, stop, N) in float64 (l·step +
/// start, the last one exactly stop), rounded to float32. l in [0, N).
float cost_volume_label_scale(const CostVolumeConfig& config, int32_t l);

/// The keyframe→frame relative pose as the reference mapper builds it (§7.1): T_KF = T_F∘T_K⁻¹
/// (float64), passed as a float32 angle-axis + translation, converted with the op's Rodrigues.
void cost_volume_frame_pose(const geometry::Se3& world_to_key, const geometry::Se3& world_to_frame,
                            Eigen::Matrix3f* R, Eigen::Vector3f* t);

/// 2×2 box downsampling of u8 RGB (H×W×3 → (H/2)×(W/2)×3): out = (a + b + c + d + 2) >> 2,
/// i.e. the mean rounded half up; the output stays a u8 image. Half-resolution pixel (x, y) is
/// centred where full-resolution (2x+1, 2y+1) corners meet, so normalized intrinsics are
/// unchanged. kInvalidArgument for null pointers or sizes below 2.
Status downsample2_rgb_u8(const uint8_t* rgb, int32_t width, int32_t height, uint8_t* out);

// ---------------------------------------------------------------------------------------------
// float32 reference (§7.1, §7.2)

/// Label tensor Z (N×h×w): Z[l] = B·λ_l in float32. `base` is B (h×w inverse depth) for the
/// narrow band; the fixed band ignores it (B ≡ 1, may be null).
Status cost_volume_labels_f32(const CostVolumeConfig& config, const float* base, float* Z);

/// Scratch of cost_volume_frame_f32: 12·h·w floats.
size_t cost_volume_frame_f32_scratch_bytes(const CostVolumeConfig& config);

/// §7.1 for one (keyframe, frame) pair at the cost-volume size h×w: for each label,
/// flow = DepthToFlow(B·λ_l), Ĩ = warp([I_f; M0], flow); A = Σ_c w_c·|I_K − Ĩ| (w = 5/32,
/// 16/32, 11/32, summed R, G, B in float32); ρ = (Σ 3×3 A, zero padded, raster order)·(1/9);
/// M = M0·Π_l[warp(M0) ≠ 0]; conf = M·(1 − (Σ_l exp(−10(ρ_l − ρ*)²) − 1)/(N − 1)).
/// key_chw / frame_chw: float 3×h×w in [−0.5, 0.5]. rho: N×h×w, conf: h×w (outputs).
Status cost_volume_frame_f32(const CostVolumeConfig& config,
                             const geometry::NormalizedIntrinsics& k, const float* key_chw,
                             const float* frame_chw, const Eigen::Matrix3f& R,
                             const Eigen::Vector3f& t, const float* base, float* rho, float* conf,
                             void* scratch, size_t scratch_bytes);

/// §7.2 running sums, in frame order: num (N×h×w) += conf·ρ, den (h×w) += conf. Zero num and
/// den before the first frame (cost_volume_clear_f32).
Status cost_volume_clear_f32(const CostVolumeConfig& config, float* num, float* den);
Status cost_volume_accumulate_f32(const CostVolumeConfig& config, const float* rho,
                                  const float* conf, float* num, float* den);
/// C = num / den, every non-finite result (0/0 where all confidences are 0) set to 0. C may
/// alias num.
Status cost_volume_finish_f32(const CostVolumeConfig& config, const float* num, const float* den,
                              float* C);

/// One frame of a cost-volume call: its u8 image (H×W×3 at the input size) and the
/// keyframe→frame pose.
struct CostVolumeFrame {
  const uint8_t* rgb = nullptr;
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t = Eigen::Vector3f::Zero();
};

/// Scratch of cost_volume_f32.
size_t cost_volume_f32_scratch_bytes(const CostVolumeConfig& config);

/// The whole float pipeline from u8 images (the float twin of cost_volume_s8): downsampling at
/// half resolution, u8 → [−0.5, 0.5], per-frame §7.1, §7.2 aggregation over frames[0..n).
/// `base` (narrow band): h×w at the cost-volume size. Outputs C (N×h×w) and, if Z is not null,
/// the label tensor. 1 <= n <= config.frames.
Status cost_volume_f32(const CostVolumeConfig& config, const geometry::NormalizedIntrinsics& k,
                       const uint8_t* key_rgb, const CostVolumeFrame* frames, int32_t n,
                       const float* base, float* C, float* Z, void* scratch, size_t scratch_bytes);

// ---------------------------------------------------------------------------------------------
// Fixed-point fast path into the int8 network input

/// Integer constants of the fixed-point format (docs/mapping.md "Fixed point").
/// Sample values are v = 2·u8 − 255 (real v/510, zero padding is exactly 0); the bilinear
/// weights are Q15 per axis; the warped value is kept in Q10 units of v; a per-label-pixel cost
/// S = Σ_{3×3} (5·D_R + 16·D_G + 11·D_B) (D = |K − Ĩ| in Q10) is an exact integer with
/// ρ = S / kCostVolumeCostDenominator.
constexpr int64_t kCostVolumeCostDenominator = int64_t{9} * 32 * 510 * 1024;  // 150,405,120
constexpr int64_t kCostVolumeConfOne = int64_t{1} << 30;                      ///< conf in Q30

/// Integer parameters for writing one network input tensor, prepared once (e.g. at Mapper
/// init) from the tensor's float quantization; the per-call path uses only these integers.
struct CostVolumeQuant {
  int32_t labels = 0;
  int32_t channels = 0;         ///< channels of the input tensor (3 + N, or 4 + N for refine)
  int32_t cost_channel = 0;     ///< channel of C_0 (3 for fb_input / nb_input, 4 for refine_input)
  bool write_rgb = true;        ///< also write the keyframe RGB into channels 0..2
  int8_t rgb_lut[3][256] = {};  ///< q of u8/255 − 0.5 per RGB channel (quantize_s8 rounding)
  int32_t mult[kMaxCostVolumeLabels] = {};   ///< C_l: q = zp + round(S̄·mult·2^(shift−31))
  int32_t shift[kMaxCostVolumeLabels] = {};  ///< (S̄ = aggregated cost in 1/denominator units)
  int32_t zero_point[kMaxCostVolumeLabels] = {};
  /// The sampling-row kernel, an entry of the caller's KernelTable (cost_volume_select_kernel;
  /// the table must outlive q); null: the scalar reference. Every kernel gives the same bytes.
  const KernelEntry* row_kernel = nullptr;
  const char* row_kernel_name = "cost_volume_row_reference";
};

/// Prepares `*out` for a tensor of `channels` channels quantized by `quant` (per tensor,
/// count 1, or per channel, count == channels, axis 3), with the costs at channels
/// [cost_channel, cost_channel + N). The multipliers 1/(denominator·s_l) are derived once in
/// float64 (frexp, the quant/ rule; below 2^-32 the channel is dead and writes zp).
/// kInvalidArgument for a bad layout, non-positive scales or zero points outside [-128, 127].
Status cost_volume_prepare_s8(const CostVolumeConfig& config, const QuantParams& quant,
                              int32_t channels, int32_t cost_channel, bool write_rgb,
                              CostVolumeQuant* out);

/// Chooses q's sampling-row kernel from `kernels` (e.g. default_kernels(): AVX2, SSE4.1,
/// aarch64 NEON, then the reference) by the planner's rule: the first entry of
/// kernels.stage(StageKernel::kCostVolumeRow) whose ISA is in kernels.runnable and
/// options.allowed and, with options.force_isa, equals options.forced; the reference entry
/// when none is. Call it after cost_volume_prepare_s8 (which resets the choice). The output
/// bytes do not depend on it.
void cost_volume_select_kernel(const KernelTable& kernels, const EngineOptions& options,
                               CostVolumeQuant* q);

/// Scratch of cost_volume_s8 run by `threads` workers (the exp table and at half resolution
/// the downsampled images, and per worker rows of costs per frame and the aggregation row);
/// 0 for a bad configuration or thread count.
size_t cost_volume_scratch_bytes(const CostVolumeConfig& config, int32_t threads = 1);

/// The fast path: the aggregated cost volume over frames[0..n) (1 <= n <= config.frames),
/// quantized straight into `out` (s8 NHWC [1, h, w, channels], pixel_stride >= channels, h×w
/// the cost-volume size), together with the keyframe RGB if q.write_rgb. Other channels (the
/// refine input's D_nb1) are left untouched. `base`: narrow band B (h×w float inverse depth).
/// Deterministic bit for bit; agrees with cost_volume_f32 quantized by the same parameters to
/// within 1 LSB where the aggregate is well conditioned (docs/mapping.md). No allocation.
/// `pool` (optional): its workers compute contiguous bands of rows, each in its own part of the
/// scratch (cost_volume_scratch_bytes(config, pool->num_threads())); the bytes are the same
/// for any thread count.
Status cost_volume_s8(const CostVolumeConfig& config, const CostVolumeQuant& q,
                      const geometry::NormalizedIntrinsics& k, const uint8_t* key_rgb,
                      const CostVolumeFrame* frames, int32_t n, const float* base,
                      const TensorView& out, void* scratch, size_t scratch_bytes,
                      ThreadPool* pool = nullptr);

/// Operation counts of one cost-volume call with n frames (for the cost rows): label-pixels
/// (projections + 4-tap samples) and a MAC-equivalent count (docs/mapping.md).
struct CostVolumeOps {
  int64_t label_pixels = 0;
  int64_t mac_equivalent = 0;
};
CostVolumeOps cost_volume_ops(const CostVolumeConfig& config, int32_t n);

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_MAPPING_COST_VOLUME_H_
