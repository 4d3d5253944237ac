// Will these DeepTAM models fit a board, and how fast would they run there? Computed on the host
// before anything runs: the weights plus required_arena_bytes() for the board's kernel set
// against its memory budget, and the projected single-core time of each model (per op and in
// total) from the ARM performance model (host/perf_model/perf_model.h, the one `deeptam simulate`
// and `deeptam bench --project` use).
//
//   example_simulate_board cortex-a76|cortex-a72|cortex-a55 MODEL.dtq [MODEL.dtq ...]
//
// Pass int8 models (deeptam quantize): every conv is priced at the int8 kernels' rates.
//
// The arena comes from this build's kernel table: on an x86 host the NEON kernels are not
// compiled in, so their workspaces count as the reference kernels' (the printout says so).
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/model.h"
#include "host/perf_model/perf_model.h"

using namespace deeptam;

int main(int argc, char** argv) {
  const perf::Board* board = argc > 1 ? perf::find_board(argv[1]) : nullptr;
  if (board == nullptr || argc < 3) {
    std::fprintf(stderr, "usage: %s %s MODEL.dtq...\n", argv[0], perf::board_names().c_str());
    return 2;
  }
  // The board runs the reference kernels plus NEON, and the dot-product ones if it has them.
  IsaSet isa = IsaSet::of(Isa::kReference).with(Isa::kNeon);
  if (board->loops.isa == Isa::kNeonDot) isa = isa.with(Isa::kNeonDot);
  const KernelTable& kernels = default_kernels();
  size_t total_weights = 0, total_arena = 0;
  double total_ms = 0;
  for (int i = 2; i < argc; ++i) {
    FILE* f = std::fopen(argv[i], "rb");
    if (f == nullptr) {
      std::fprintf(stderr, "%s: cannot open\n", argv[i]);
      return 1;
    }
    std::fseek(f, 0, SEEK_END);
    const size_t size = static_cast<size_t>(std::ftell(f));
    std::fseek(f, 0, SEEK_SET);
    // ModelView::parse needs a 64-byte aligned blob; it must outlive the view.
    std::unique_ptr<char, void (*)(void*)> blob(
        static_cast<char*>(std::aligned_alloc(64, (size + 63) / 64 * 64 + 64)), std::free);
    const size_t got = std::fread(blob.get(), 1, size, f);
    std::fclose(f);
    ModelView model;
    ErrorInfo err;
    if (got != size || ModelView::parse(blob.get(), size, &model, &err) != Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", argv[i], err.message());
      return 1;
    }
    ArenaRequirements req;
    if (required_arena_bytes(model, kernels, isa, EngineOptions{}, &req, &err) != Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", argv[i], err.message());
      return 1;
    }
    perf::NetProjection proj;
    std::string error;
    if (perf::project_model(argv[i], model, /*as_int8=*/false, *board, &proj, &error) !=
        Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", argv[i], error.c_str());
      return 1;
    }
    // The slowest op: where a faster kernel would pay off first.
    const perf::OpProjection* worst = nullptr;
    for (const perf::OpProjection& op : proj.ops) {
      if (worst == nullptr || op.ms > worst->ms) worst = &op;
    }
    std::printf("%s: weights %zu B, arena %zu B, %.1f MMAC, projected %.2f ms", argv[i], size,
                req.total_bytes, static_cast<double>(proj.macs) * 1e-6, proj.ms);
    if (worst != nullptr) {
      std::printf(" (slowest op %s: %.2f ms, %s-bound)", worst->shape.name.c_str(), worst->ms,
                  worst->memory_ms > worst->compute_ms ? "memory" : "compute");
    }
    std::printf("\n");
    total_weights += size;
    total_arena += req.total_bytes;
    total_ms += proj.ms;
  }
  const size_t budget = static_cast<size_t>(board->budget_mb) * 1024 * 1024;
  const bool fits = total_weights + total_arena <= budget;
  std::printf(
      "board %s (%s, %s path): weights %zu B + arenas %zu B = %.1f MiB of %lld MiB: %s; "
      "all models once: %.1f ms on one core\n",
      board->name, board->example, isa_name(board->loops.isa), total_weights, total_arena,
      static_cast<double>(total_weights + total_arena) / (1024.0 * 1024.0),
      static_cast<long long>(board->budget_mb), fits ? "fits" : "DOES NOT FIT", total_ms);
  if ((kernels.compiled.bits() & isa.bits()) != isa.bits()) {
    std::printf(
        "note: this build lacks some of the board's kernels; their workspaces are "
        "counted as the reference kernels'\n");
  }
  return fits ? 0 : 1;
}
