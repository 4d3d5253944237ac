// Memory fit of DeepTAM models on a board, computed on the host before anything runs:
// required_arena_bytes() for the board's ISA set, plus the weights, against the board's budget.
// A stub of `deeptam simulate` (no timing projection, no replay): it prints the arena and
// memory fit only.
//
//   example_simulate_board cortex-a76|cortex-a72|cortex-a55 MODEL.dtq [MODEL.dtq ...]
//
// The arena comes from this build's kernel table: on an x86 host the NEON kernels are not
// compiled in, so their workspaces count as the reference kernels' (the printout says so).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/isa.h"
#include "deeptam/model.h"

using namespace deeptam;

struct Board {
  const char* name;
  IsaSet isa;
  size_t memory_mb;  // the share of RAM the application may use
};

static const Board kBoards[] = {
    {"cortex-a76", IsaSet::of(Isa::kReference).with(Isa::kNeon).with(Isa::kNeonDot), 1024},
    {"cortex-a72", IsaSet::of(Isa::kReference).with(Isa::kNeon), 512},
    {"cortex-a55", IsaSet::of(Isa::kReference).with(Isa::kNeon).with(Isa::kNeonDot), 256},
};

int main(int argc, char** argv) {
  const Board* board = nullptr;
  for (const Board& b : kBoards) {
    if (argc > 1 && std::strcmp(argv[1], b.name) == 0) board = &b;
  }
  if (board == nullptr || argc < 3) {
    std::fprintf(stderr, "usage: %s cortex-a76|cortex-a72|cortex-a55 MODEL.dtq...\n", argv[0]);
    return 2;
  }
  const KernelTable& kernels = default_kernels();
  size_t total_weights = 0, total_arena = 0;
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
    if (required_arena_bytes(model, kernels, board->isa, EngineOptions{}, &req, &err) !=
        Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", argv[i], err.message());
      return 1;
    }
    std::printf("%-40s weights %10zu B  arena %10zu B (persistent %zu, scratch %zu)\n", argv[i],
                size, req.total_bytes, req.persistent_bytes, req.scratch_bytes);
    total_weights += size;
    total_arena += req.total_bytes;
  }
  const size_t budget = board->memory_mb * 1024 * 1024;
  const bool fits = total_weights + total_arena <= budget;
  std::printf("board %s: weights %zu B + arenas %zu B = %.1f MiB of %zu MiB: %s\n", board->name,
              total_weights, total_arena,
              static_cast<double>(total_weights + total_arena) / (1024.0 * 1024.0),
              board->memory_mb, fits ? "fits" : "DOES NOT FIT");
  if ((kernels.compiled.bits() & board->isa.bits()) != board->isa.bits()) {
    std::printf("note: this build lacks some of the board's kernels; their workspaces are "
                "counted as the reference kernels'\n");
  }
  return fits ? 0 : 1;
}
