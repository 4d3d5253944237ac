// One tracking level's network inputs (docs/design.md §5.1 A/B): decimation, three renderings,
// 14 + 2 channel NHWC packing with non-finite → 0. Scratch layout (floats, level size P = W_l·H_l):
// key image 3P | key depth P | 1.2·depth P | near img 3P | near dep P | far img 3P | far dep P |
// near2 img 3P | near2 dep P | current image 3P (20P) | the projections of near and of near2 (far
// renders near's) | one set of splat sums that the three renderings share (each worker renders
// its own rows of the three one after the other). With a pool the renderings are split by rows
// over its workers (LevelWork below); every split gives the same bytes, so the outputs do not
// depend on the thread count.
#include "deeptam/geometry/tracking_input.h"

#include <cmath>

#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"

namespace deeptam {
namespace geometry {
namespace {

constexpr size_t kScratchPlanes = 20;
constexpr int32_t kMaxWorkers = 64;  // a larger pool leaves the level to the calling thread

bool level_size(int32_t width, int32_t height, int32_t level, int32_t* w, int32_t* h) {
  const int32_t steps = tracking_level_steps(level);
  if (steps < 0 || width < 1 || height < 1) return false;
  if (width % (1 << steps) != 0 || height % (1 << steps) != 0) return false;
  *w = width >> steps;
  *h = height >> steps;
  return true;
}

Status decimate_image(const ImageRef& im, int32_t steps, float* out_chw) {
  if (im.format == ImageFormat::kRgbU8Hwc) {
    return decimate_rgb_u8(static_cast<const uint8_t*>(im.data), im.width, im.height, steps,
                           out_chw);
  }
  return decimate(static_cast<const float*>(im.data), 3, im.width, im.height, steps, out_chw);
}

inline float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.0f; }

// The work of one level over its scratch planes: three renderings (near, far, near2) and the
// current image's decimation, then the packing of the network inputs. With n workers each
// rendering is split by rows (transfer_keyframe_project / _render, the same bytes for any
// split): worker w projects source band w of near and near2 (far renders near's projections:
// the same depth and pose) and renders target band w of all three, with a barrier between the
// phases, then packs band w of the inputs.
struct LevelWork {
  float *key_img, *key_dep, *key_dep12, *near_img, *near_dep, *far_img, *far_dep, *near2_img,
      *near2_dep, *cur_img;
  uint8_t* projections[2];  // near's (far reads them too) and near2's
  float* sums;              // the splat sums, shared
  size_t P, projection_bytes;
  int32_t w, h, steps;
  NormalizedIntrinsics k;
  Eigen::Matrix3f R;
  Eigen::Vector3f t;
  const ImageRef* current;
  float* flow_input;
  float* depth_input;
  ThreadPool* pool = nullptr;
  int32_t workers = 1;
  Status status[kMaxWorkers];

  TransferArgs rendering(int32_t i) const {
    TransferArgs a;
    a.image = key_img;
    a.channels = 3;
    a.depth = i == 2 ? key_dep12 : key_dep;  // near2: TF's depth_key * 1.2
    a.width = w;
    a.height = h;
    a.k = k;
    a.R = R;
    a.t = t;
    a.options.pass_near = i != 1;
    a.image2 = i == 0 ? near_img : (i == 1 ? far_img : near2_img);
    a.depth2 = i == 0 ? near_dep : (i == 1 ? far_dep : near2_dep);
    a.sums = sums;
    if (i == 1) {
      a.projections = projections[0];  // far: the same depth, camera and pose as near
    } else {
      a.scratch = projections[i / 2];
      a.scratch_bytes = projection_bytes;
    }
    return a;
  }

  void pack_rows(int32_t y0, int32_t y1) const {
    for (size_t q = static_cast<size_t>(y0) * static_cast<size_t>(w);
         q < static_cast<size_t>(y1) * static_cast<size_t>(w); ++q) {
      float* o = flow_input + q * 14;
      for (size_t c = 0; c < 3; ++c) {
        o[c] = finite_or_zero(near_img[c * P + q]);
        o[3 + c] = finite_or_zero(far_img[c * P + q]);
        o[6 + c] = finite_or_zero(near2_img[c * P + q]);
        o[11 + c] = finite_or_zero(cur_img[c * P + q]);
      }
      o[9] = finite_or_zero(near_dep[q]);
      o[10] = finite_or_zero(far_dep[q]);
      if (depth_input != nullptr) {
        depth_input[q * 2] = o[9];
        depth_input[q * 2 + 1] = o[10];
      }
    }
  }

  Status run(int32_t worker) {
    const int32_t y0 = static_cast<int32_t>(int64_t{h} * worker / workers);
    const int32_t y1 = static_cast<int32_t>(int64_t{h} * (worker + 1) / workers);
    Status s = Status::kOk;
    const auto keep = [&s](Status r) {
      if (s == Status::kOk) s = r;
    };
    TransferArgs r[3] = {rendering(0), rendering(1), rendering(2)};
    keep(transfer_keyframe_project(r[0], y0, y1));
    keep(transfer_keyframe_project(r[2], y0, y1));
    if (worker == workers - 1) keep(decimate_image(*current, steps, cur_img));
    if (pool != nullptr) pool->barrier(worker);
    for (const TransferArgs& a : r) keep(transfer_keyframe_render(a, y0, y1));
    if (pool != nullptr) pool->barrier(worker);
    if (s == Status::kOk) pack_rows(y0, y1);
    return s;
  }
  static void run_worker(void* ctx, int32_t worker) {
    LevelWork* self = static_cast<LevelWork*>(ctx);
    self->status[worker] = self->run(worker);
  }
};

}  // namespace

int32_t tracking_level_steps(int32_t level) { return level >= 1 && level <= 3 ? 3 - level : -1; }

size_t tracking_input_scratch_bytes(int32_t width, int32_t height, int32_t level) {
  int32_t w, h;
  if (!level_size(width, height, level, &w, &h)) return 0;
  return kScratchPlanes * static_cast<size_t>(w) * static_cast<size_t>(h) * sizeof(float) +
         2 * transfer_keyframe_projection_bytes(w, h) + transfer_keyframe_sums_bytes(w, h, 3);
}

Status build_tracking_input(const ImageRef& key_image, const float* key_inverse_depth,
                            const ImageRef& current_image, const NormalizedIntrinsics& k,
                            const RelativePose& guess, int32_t level, float* flow_input,
                            float* depth_input, void* scratch, size_t scratch_bytes,
                            ThreadPool* pool) {
  int32_t w, h;
  if (key_image.data == nullptr || current_image.data == nullptr || key_inverse_depth == nullptr ||
      flow_input == nullptr || scratch == nullptr || key_image.width != current_image.width ||
      key_image.height != current_image.height ||
      !level_size(key_image.width, key_image.height, level, &w, &h) ||
      scratch_bytes < tracking_input_scratch_bytes(key_image.width, key_image.height, level) ||
      reinterpret_cast<uintptr_t>(scratch) % alignof(float) != 0) {
    return Status::kInvalidArgument;
  }
  const int32_t steps = tracking_level_steps(level);
  const size_t P = static_cast<size_t>(w) * static_cast<size_t>(h);
  float* s = static_cast<float*>(scratch);
  LevelWork t;
  t.key_img = s;
  t.key_dep = t.key_img + 3 * P;
  t.key_dep12 = t.key_dep + P;
  t.near_img = t.key_dep12 + P;
  t.near_dep = t.near_img + 3 * P;
  t.far_img = t.near_dep + P;
  t.far_dep = t.far_img + 3 * P;
  t.near2_img = t.far_dep + P;
  t.near2_dep = t.near2_img + 3 * P;
  t.cur_img = t.near2_dep + P;
  t.projection_bytes = transfer_keyframe_projection_bytes(w, h);
  t.projections[0] = reinterpret_cast<uint8_t*>(t.cur_img + 3 * P);
  t.projections[1] = t.projections[0] + t.projection_bytes;
  t.sums = reinterpret_cast<float*>(t.projections[1] + t.projection_bytes);
  t.P = P;
  t.w = w;
  t.h = h;
  t.steps = steps;
  t.k = k;
  t.current = &current_image;

  DEEPTAM_RETURN_IF_ERROR(decimate_image(key_image, steps, t.key_img));
  DEEPTAM_RETURN_IF_ERROR(
      decimate(key_inverse_depth, 1, key_image.width, key_image.height, steps, t.key_dep));
  for (size_t i = 0; i < P; ++i) t.key_dep12[i] = 1.2f * t.key_dep[i];  // TF: depth_key * 1.2

  t.R = angle_axis_to_rotation_matrix(guess.r);
  t.t = guess.t;
  t.flow_input = flow_input;
  t.depth_input = depth_input;
  if (pool != nullptr && pool->num_threads() > 1 && pool->num_threads() <= kMaxWorkers) {
    t.pool = pool;
    t.workers = pool->num_threads();
    pool->run(&LevelWork::run_worker, &t);
  } else {
    t.status[0] = t.run(0);
  }
  for (int32_t i = 0; i < t.workers; ++i) DEEPTAM_RETURN_IF_ERROR(t.status[i]);
  return Status::kOk;
}

}  // namespace geometry
}  // namespace deeptam
