// Internal helpers shared by lib/core, lib/tracking, lib/mapping and lib/system: graph input /
// output lookup by tensor name, shape checks and 64-byte arena alignment. Header-only; no heap, no
// exceptions.
#ifndef DEEPTAM_LIB_CORE_MODEL_LOOKUP_H_
#define DEEPTAM_LIB_CORE_MODEL_LOOKUP_H_

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/engine.h"
#include "deeptam/error.h"
#include "deeptam/model.h"

namespace deeptam {
namespace internal {

constexpr size_t kArenaAlign = 64;

/// v rounded up to the arena alignment: the one rounding of every arena and scratch layout in lib.
constexpr size_t arena_align_up(size_t v) {
  return (v + kArenaAlign - 1) / kArenaAlign * kArenaAlign;
}

// The graph input index of the tensor called `name`, or -1.
inline int32_t graph_input_index(const ModelView& m, const char* name) {
  const int32_t t = m.find_tensor(name);
  if (t < 0) return -1;
  for (int32_t i = 0; i < m.num_inputs(); ++i) {
    if (m.input(i) == t) return i;
  }
  return -1;
}

// The first graph output whose tensor name contains `name` (the quantizer may append a suffix to
// a dequantized copy), or -1.
inline int32_t graph_output_containing(const ModelView& m, const char* name) {
  for (int32_t i = 0; i < m.num_outputs(); ++i) {
    if (std::strstr(m.tensor(m.output(i)).name, name) != nullptr) return i;
  }
  return -1;
}

inline bool dims_are(const TensorInfo& t, int32_t d0, int32_t d1, int32_t d2, int32_t d3) {
  return t.rank == 4 && t.dims[0] == d0 && t.dims[1] == d1 && t.dims[2] == d2 && t.dims[3] == d3;
}

inline size_t tensor_bytes(const TensorInfo& t) {
  return static_cast<size_t>(t.elements()) * dtype_size(t.dtype);
}

// An init() arena: 64-byte aligned and at least `needed` bytes. `who` prefixes the message
// ("tracker", "mapper").
inline Status check_arena(ByteSpan arena, size_t needed, const char* who, ErrorInfo* err) {
  if (arena.data == nullptr || reinterpret_cast<uintptr_t>(arena.data) % kArenaAlign != 0) {
    return err->set(Status::kMisaligned, "%s: arena %p is not 64-byte aligned", who, arena.data);
  }
  if (arena.bytes < needed) {
    return err->set(Status::kArenaTooSmall, "%s: arena has %zu bytes, needs %zu (%zu missing)", who,
                    arena.bytes, needed, needed - arena.bytes);
  }
  return Status::kOk;
}

}  // namespace internal
}  // namespace deeptam

#endif  // DEEPTAM_LIB_CORE_MODEL_LOOKUP_H_
