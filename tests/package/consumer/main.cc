// Parses a .dtq model with the installed libdeeptam and prints its arena requirement.
#include <cstdio>
#include <cstdlib>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#if CONSUMER_HAVE_V4L2
#include "ports/capture/v4l2/pixel_convert.h"
#endif

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  FILE* f = std::fopen(argv[1], "rb");
  if (f == nullptr) return 1;
  std::fseek(f, 0, SEEK_END);
  const size_t size = static_cast<size_t>(std::ftell(f));
  std::fseek(f, 0, SEEK_SET);
  void* blob = std::aligned_alloc(64, (size + 63) / 64 * 64);  // ModelView needs 64-byte alignment
  if (std::fread(blob, 1, size, f) != size) return 1;
  std::fclose(f);
  deeptam::ModelView model;
  deeptam::ErrorInfo err;
  if (deeptam::ModelView::parse(blob, size, &model, &err) != deeptam::Status::kOk) {
    std::fprintf(stderr, "parse: %s\n", err.message());
    return 1;
  }
  const deeptam::KernelTable& kernels = deeptam::default_kernels();
  deeptam::ArenaRequirements req;
  if (deeptam::required_arena_bytes(model, kernels, kernels.runnable, {}, &req, &err) !=
      deeptam::Status::kOk) {
    std::fprintf(stderr, "arena: %s\n", err.message());
    return 1;
  }
  std::printf("required_arena_bytes %zu\n", req.total_bytes);
#if CONSUMER_HAVE_V4L2
  std::printf("capture_v4l2 %s\n",
              deeptam::capture::pixel_format_name(deeptam::capture::PixelFormat::kNv12));
#endif
  std::free(blob);
  return 0;
}
