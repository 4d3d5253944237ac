// One tracking level's network inputs (docs/design.md §5.1 A/B): decimation, three renderings,
// 14 + 2 channel NHWC packing with non-finite → 0. Scratch layout (floats, level size P = W_l·H_l):
// key image 3P | key depth P | 1.2·depth P | near img 3P | near dep P | far img 3P | far dep P |
// near2 img 3P | near2 dep P | current image 3P (20P) | three transfer_keyframe scratches. The
// three renderings and the current image's decimation are independent (each its own output and
// scratch): with a pool they run as four tasks over its workers, each the same sequential code,
// so the outputs are the same bytes for any thread count.
#include "deeptam/geometry/tracking_input.h"

#include <cmath>

#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"

namespace deeptam {
namespace geometry {
namespace {

constexpr size_t kScratchPlanes = 20;
constexpr int32_t kTasks = 4;  // near, far, near2 renderings; current image decimation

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

// The four independent tasks of one level over its scratch planes.
struct LevelTasks {
  float *key_img, *key_dep, *key_dep12, *near_img, *near_dep, *far_img, *far_dep, *near2_img,
      *near2_dep, *wsum, *cur_img;
  size_t P, wsum_bytes;  // wsum: three transfer_keyframe scratches of wsum_bytes each
  int32_t w, h, steps;
  NormalizedIntrinsics k;
  Eigen::Matrix3f R;
  Eigen::Vector3f t;
  const ImageRef* current;
  int32_t workers = 1;
  Status status[kTasks] = {Status::kOk, Status::kOk, Status::kOk, Status::kOk};

  Status run(int32_t task) {
    uint8_t* const scratch = reinterpret_cast<uint8_t*>(wsum);
    TransferOptions near_opt, far_opt;
    far_opt.pass_near = false;
    switch (task) {
      case 0:
        return transfer_keyframe(key_img, 3, key_dep, w, h, k, R, t, near_opt, near_img, near_dep,
                                 scratch, wsum_bytes);
      case 1:
        return transfer_keyframe(key_img, 3, key_dep, w, h, k, R, t, far_opt, far_img, far_dep,
                                 scratch + wsum_bytes, wsum_bytes);
      case 2:
        return transfer_keyframe(key_img, 3, key_dep12, w, h, k, R, t, near_opt, near2_img,
                                 near2_dep, scratch + 2 * wsum_bytes, wsum_bytes);
      default:
        return decimate_image(*current, steps, cur_img);
    }
  }
  // Worker `worker` of n runs tasks worker, worker + n, ...
  static void run_worker(void* ctx, int32_t worker) {
    LevelTasks* self = static_cast<LevelTasks*>(ctx);
    for (int32_t i = worker; i < kTasks; i += self->workers) self->status[i] = self->run(i);
  }
};

}  // namespace

int32_t tracking_level_steps(int32_t level) { return level >= 1 && level <= 3 ? 3 - level : -1; }

size_t tracking_input_scratch_bytes(int32_t width, int32_t height, int32_t level) {
  int32_t w, h;
  if (!level_size(width, height, level, &w, &h)) return 0;
  return kScratchPlanes * static_cast<size_t>(w) * static_cast<size_t>(h) * sizeof(float) +
         3 * transfer_keyframe_scratch_bytes(w, h);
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
  LevelTasks t;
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
  t.wsum = t.cur_img + 3 * P;
  t.wsum_bytes = transfer_keyframe_scratch_bytes(w, h);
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
  if (pool != nullptr && pool->num_threads() > 1) {
    t.workers = pool->num_threads();
    pool->run(&LevelTasks::run_worker, &t);
  } else {
    for (int32_t i = 0; i < kTasks; ++i) t.status[i] = t.run(i);
  }
  for (int32_t i = 0; i < kTasks; ++i) DEEPTAM_RETURN_IF_ERROR(t.status[i]);
  const float* near_img = t.near_img;
  const float* near_dep = t.near_dep;
  const float* far_img = t.far_img;
  const float* far_dep = t.far_dep;
  const float* near2_img = t.near2_img;
  const float* cur_img = t.cur_img;

  for (size_t q = 0; q < P; ++q) {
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
  return Status::kOk;
}

}  // namespace geometry
}  // namespace deeptam
