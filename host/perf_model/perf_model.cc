// ARM performance model (host/perf_model/perf_model.h). The loop table below is the only place the
// llvm-mca figures live; docs/performance-arm.md describes how they were obtained.
#include "host/perf_model/perf_model.h"

#include <algorithm>
#include <cmath>

#include "deeptam/model_stats.h"

namespace deeptam {
namespace perf {
namespace {

// Cycles per iteration of our own ARM inner loops, from llvm-mca 19.1.7
// (`llvm-mca-19 -mtriple=aarch64 -mcpu=CPU -iterations=200`, Total Cycles / 200) on the loops of
// `aarch64-linux-gnu-g++ 12.2 -std=c++17 -O3 -S` (the Release flags the aarch64 preset builds
// with; -O2 leaves the per-pixel loops rolled and keeps the accumulators in memory, 3x slower) of
// ports/arm/conv2d_s8_neon_dot.cc (-march=armv8.2-a+dotprod), conv2d_s8_neon.cc,
// fc_s8_neon_dot.cc and fc_s8_neon.cc (-march=armv8-a). The loop bodies are taken from the .s
// with the .s script of docs/performance-arm.md. The epilogues are requant_tile<kLeaky, g>()
// (ports/arm/requant_neon.h) and the store_pixel() of ports/arm/conv_s8_core_neon{,_dot}.h for
// one tile (8 or 4 pixels) in a wrapper: straight-line code, Total Cycles / 200 per pixel (the
// former 64-bit epilogue, timed as a per-pixel loop the same way: 16.4 / 23.2 / 68.0 plain NEON,
// 30.6 / - / 107.0 dot product). kLeaky
// is what every DeepTAM layer but the heads needs (leaky ReLU; no shift >= 0: counted on the
// shipped model); the heads' plain kind (12.2 / 36.3 cycles per pixel at g = 4) is priced the
// same. The dot-product kernel computes only the live 4-channel groups g of a layer's last
// block (Cout not a multiple of 16), so its loops are timed per g = 1, 2, 3, 4:
//
//   loop (MACs / iteration)                       instr  neoverse-n1  cortex-a72  cortex-a55
//   neon_dot main: 64 SDOT, 4 px x 16 oc x 16 K     84       34.1          -         168.0
//   neon_dot tail: 16 SDOT, 4 px x 16 oc x 4 K      30       10.0          -          35.0
//   neon_dot epilogue, 1 px x 16 oc (per tile / 4)  50       22.0          -          62.5
//   neon main: 64 SMLAL, 8 px x 8 oc x 4 K          86-94    64.1        64.1        99-125
//   neon epilogue, 1 px x 8 oc (per tile / 8)       23       10.6        13.4         29.4
//   fc neon_dot: 8 SDOT, 16 in x 4 rows             17        4.06         -          29.0
//   fc neon: 16 SMLAL, 16 in x 4 rows               33       16.1        16.1         38.0
//
// and for a last block of g = 1, 2, 3 groups (4, 8, 12 channels), neoverse-n1 / cortex-a55:
//   neon_dot main (16g SDOT)      8.07 19.6 26.1 / 57.0 116.0 97.0
//   neon_dot tail (4g SDOT)       4.05 6.05 8.05 / 20.0 25.0 31.0
//   neon_dot epilogue, 1 px       7.78 11.7 16.8 / 19.0 32.5 47.8
//
// The cost volume's sampling row (ports/arm/cost_volume_row_neon.cc, -march=armv8-a
// -ffp-contract=off, 4 label-pixels per iteration of the label loop, the warp stepped along the
// row with one FDIV): the path of a label whose 4 pixels all sample inside the image (both
// `any()` branches taken), its blocks concatenated in execution order from the .s (internal
// branches dropped). The window path (all taps inside, one floor row, floor columns within 8
// px: 12 TBL from two 32-byte row windows) took 94.9 % of those label vectors on 7-Scenes
// 400-429 and 92.6 % on SUN3D frag1 0-29 (counted under qemu); the model takes 93 %. Per
// iteration:
//   row, narrow band, window path                  243      109.2       180.2        325.0
//   row, narrow band, 4 scalar loads per tap       346      148.2       214.3        404.0
//   priced (93 % window)                                    111.9       182.6        330.5
// (the row before issue #25, a 3-D transform per sample and 2-3 FDIV: 187.1 / 322.2 / 468.0;
// the #25 row before the window path: 152.1 / 221.2 / 341.0).
// The model prices every cost volume at the narrow-band figure / 4 per label-pixel (6 of the 7
// cost volumes of a keyframe are narrow band). The rest of cost_volume_s8 (3x3 box, confidence,
// aggregation, requantization) is scalar; it took 10 % of the scalar fast path's time on the
// x86 host (perf), and is priced at 10 % of the former scalar assumption (34 MAC-eq x 3 / 4 / 6
// cycles on A76 / A72 / A55).
//
// Cortex-A76 uses the neoverse-n1 model (the same core design; LLVM's cortex-a76 target
// schedules with an older, coarser model). Cortex-A72 has no dot product, so it runs neon.
// Fields: isa, tile px, tile oc, oc per group, K main, K tail, then per g = 1..4 groups the main,
// tail and epilogue cycles, then the fc loop (inputs, rows, cycles).
// One row per loop table reads better than wrapped initializers.
// clang-format off
constexpr LoopTiming kDotN1{Isa::kNeonDot, 4, 16, 4, 16, 4, {8.07, 19.6, 26.1, 34.1},
                            {4.05, 6.05, 8.05, 10.0}, {7.78, 11.7, 16.8, 22.0}, 16, 4, 4.06};
constexpr LoopTiming kDotA55{Isa::kNeonDot, 4, 16, 4, 16, 4, {57.0, 116.0, 97.0, 168.0},
                             {20.0, 25.0, 31.0, 35.0}, {19.0, 32.5, 47.8, 62.5}, 16, 4, 29.0};
constexpr LoopTiming kNeonA72{Isa::kNeon, 8, 8, 0, 4, 4, {64.1}, {64.1}, {13.4}, 16, 4, 16.1};
// clang-format on

std::vector<Board> make_boards() {
  std::vector<Board> b(3);
  // Raspberry Pi 5: BCM2712, 4x Cortex-A76 at 2.4 GHz, LPDDR4X-4267 on a 32-bit bus (17 GB/s
  // peak); one core sustains about half of it in STREAM-like copies (assumed 8 GB/s).
  b[0].name = "cortex-a76";
  b[0].example = "Raspberry Pi 5 (BCM2712, 2.4 GHz, 4 GB LPDDR4X)";
  b[0].mca_cpu = "neoverse-n1";
  b[0].ghz = 2.4;
  b[0].dram_gbs = 8.0;
  b[0].ram_mb = 4096;
  b[0].budget_mb = 1024;
  b[0].loops = kDotN1;
  b[0].cost_volume_row_cycles = 111.9 / 4;
  b[0].cost_volume_rest_cycles = 10.2;
  // Tracking inputs: 212 ns per level pixel on the x86 host at 2.45 GHz (one pass, the three
  // levels, bench/tracking_input_bench.cc, before pass 2 of the renderings reused pass 1's
  // projections) = 520 cycles, times 0.871 for that change (callgrind: 144.5 M against 165.8 M
  // instructions per level-3 input) = 453, times 0.689 for the row-split renderings (far reuses
  // near's projections, phase 2 templated on the channel count and z-buffer direction:
  // callgrind 99.6 M against 144.5 M) = 312; an A76 is assumed to run this scalar float code at
  // the host's cycles per pixel, an A72 at 1.33x and an A55 at 2x as many.
  b[0].tracking_input_cycles = 202;
  b[0].cores = 4;
  b[0].dram_total_gbs = 12.0;  // assumed: ~70 % of the 17 GB/s peak with all cores streaming
  // Raspberry Pi 4: BCM2711, 4x Cortex-A72 at 1.8 GHz (boards since 2020), LPDDR4-3200, 32-bit
  // (12.8 GB/s peak), about 4 GB/s for one core.
  b[1].name = "cortex-a72";
  b[1].example = "Raspberry Pi 4 (BCM2711, 1.8 GHz, 4 GB LPDDR4)";
  b[1].mca_cpu = "cortex-a72";
  b[1].ghz = 1.8;
  b[1].dram_gbs = 4.0;
  b[1].ram_mb = 4096;
  b[1].budget_mb = 1024;
  b[1].loops = kNeonA72;
  b[1].cost_volume_row_cycles = 182.6 / 4;
  b[1].cost_volume_rest_cycles = 13.6;
  b[1].tracking_input_cycles = 270;
  b[1].cores = 4;
  b[1].dram_total_gbs = 8.0;  // assumed: ~60 % of the 12.8 GB/s peak
  // A typical Cortex-A55 board (e.g. RK3568 at 2.0 GHz, 2 GB LPDDR4; the RK3566 runs at 1.8),
  // in-order core: about 3 GB/s for one core.
  b[2].name = "cortex-a55";
  b[2].example = "typical RK3568 board (2.0 GHz, 2 GB LPDDR4)";
  b[2].mca_cpu = "cortex-a55";
  b[2].ghz = 2.0;
  b[2].dram_gbs = 3.0;
  b[2].ram_mb = 2048;
  b[2].budget_mb = 512;
  b[2].loops = kDotA55;
  b[2].bytes_per_cycle = 8;  // in-order: a q load + store every second cycle
  b[2].elementwise_cycles = 2;
  b[2].softmax_cycles = 16;
  b[2].cost_volume_row_cycles = 330.5 / 4;
  b[2].cost_volume_rest_cycles = 20.4;
  b[2].tracking_input_cycles = 404;
  b[2].cores = 4;
  b[2].dram_total_gbs = 6.0;  // assumed
  b[2].barrier_us = 2.0;      // in-order cores, slower cache-line transfers (assumed)
  return b;
}

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

// Cycles of the conv tile loops over one output plane of ho x wo pixels, kh kernel rows of K =
// kdim elements, cout channels (conv2d; tconv2d calls it per phase).
double conv_cycles(const LoopTiming& t, int64_t ho, int64_t wo, int64_t kh, int64_t kdim,
                   int64_t cout, int64_t* tile_macs) {
  if (ho <= 0 || wo <= 0 || kdim <= 0 || cout <= 0) return 0;
  const int64_t kp = ceil_div(kdim, 4) * 4;  // every kernel row padded to a multiple of 4
  const int64_t n_main = kp / t.k_main;
  const int64_t n_tail = (kp % t.k_main) / t.k_tail;
  const int64_t pixel_tiles = ho * ceil_div(wo, t.tile_px);
  const int64_t groups = t.oc_group > 0 ? t.tile_oc / t.oc_group : 1;
  // One tile of a block of g groups (g - 1 indexes the loop table).
  auto tile = [&](int64_t g) {
    return static_cast<double>(kh) * (static_cast<double>(n_main) * t.main_cycles[g - 1] +
                                      static_cast<double>(n_tail) * t.tail_cycles[g - 1]) +
           t.tile_px * t.epilogue_cycles_px[g - 1];
  };
  const int64_t full = cout / t.tile_oc, rest = cout % t.tile_oc;
  const int64_t rest_groups =
      rest == 0 ? 0 : (t.oc_group > 0 ? ceil_div(rest, t.oc_group) : groups);
  const int64_t computed_oc = full * t.tile_oc + rest_groups * (t.tile_oc / groups);
  *tile_macs += pixel_tiles * t.tile_px * computed_oc * kh * kp;
  return static_cast<double>(pixel_tiles) *
         (static_cast<double>(full) * tile(groups) + (rest_groups > 0 ? tile(rest_groups) : 0.0));
}

double ms_of(double cycles, const Board& b) { return cycles / (b.ghz * 1e6); }

}  // namespace

const std::vector<Board>& boards() {
  static const std::vector<Board> b = make_boards();
  return b;
}

Board partition(const Board& board, int32_t cores, int32_t of) {
  Board b = board;
  b.threads = std::max(1, cores);
  if (of > cores && of > 0) {
    b.dram_total_gbs = std::max(b.dram_gbs, board.dram_total_gbs * b.threads / of);
  }
  return b;
}

const Board* find_board(const std::string& name) {
  for (const Board& b : boards()) {
    if (name == b.name) return &b;
  }
  return nullptr;
}

std::string board_names() {
  std::string s;
  for (const Board& b : boards()) s += (s.empty() ? "" : ", ") + std::string(b.name);
  return s;
}

std::string kernel_class(const LayerShape& l) {
  switch (l.op) {
    case OpType::kConv2d:
      if (l.cout <= 4) return "conv_cout_le4";
      return l.cin <= 4 ? "conv_cin_le4" : "conv";
    case OpType::kTConv2d:
      return "tconv";
    case OpType::kFullyConnected:
      return "fc";
    default:
      return op_type_name(l.op);
  }
}

const std::vector<std::string>& kernel_classes() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v = {"conv", "conv_cout_le4",  "conv_cin_le4", "tconv",
                                  "fc",   "tracking_input", "cost_volume"};
    for (const OpType op :
         {OpType::kAdd, OpType::kConcat, OpType::kCrop, OpType::kResizeNearest, OpType::kSoftmax,
          OpType::kSoftArgmin, OpType::kQuantize, OpType::kDequantize, OpType::kAbsTanh}) {
      v.push_back(op_type_name(op));
    }
    return v;
  }();
  return names;
}

double speedup_of(const Board& b, const std::string& kernel_class) {
  for (const KernelSpeedup& s : b.speedups) {
    if (s.kernel_class == kernel_class && s.factor > 0) return s.factor;
  }
  return 1.0;
}

OpProjection project_layer(const LayerShape& l, const Board& b) {
  OpProjection p;
  p.shape = l;
  p.kernel_class = kernel_class(l);
  const LoopTiming& t = b.loops;
  const double in_bytes = static_cast<double>(l.h) * l.w * l.cin * l.in_bytes_per_elem;
  const double out_elems = static_cast<double>(l.ho) * l.wo * l.cout;
  const double out_bytes = out_elems * l.out_bytes_per_elem;
  double cycles = 0, bytes = 0;
  switch (l.op) {
    case OpType::kConv2d: {
      p.macs = int64_t{l.ho} * l.wo * l.kh * l.kw * l.cin * l.cout;
      cycles = conv_cycles(t, l.ho, l.wo, l.kh, int64_t{l.kw} * l.cin, l.cout, &p.tile_macs);
      // Row buffer: each output row copies its kh input rows (padded width) once.
      const double row_w = static_cast<double>(l.wo - 1) * l.sw + l.kw;
      cycles += static_cast<double>(l.ho) * l.kh * row_w * l.cin / b.bytes_per_cycle;
      bytes = in_bytes + out_bytes + static_cast<double>(l.weight_bytes);
      break;
    }
    case OpType::kTConv2d: {
      p.macs = int64_t{l.h} * l.w * l.kh * l.kw * l.cin * l.cout;
      // Per output phase: (kh / sh) x (kw / sw) taps over (ho / sh) x (wo / sw) pixels.
      const int64_t th = std::max<int64_t>(1, l.kh / l.sh), tw = std::max<int64_t>(1, l.kw / l.sw);
      for (int py = 0; py < l.sh; ++py) {
        for (int px = 0; px < l.sw; ++px) {
          const int64_t ph = ceil_div(l.ho - py, l.sh), pw = ceil_div(l.wo - px, l.sw);
          cycles += conv_cycles(t, ph, pw, th, tw * l.cin, l.cout, &p.tile_macs);
          cycles += static_cast<double>(ph * th) * static_cast<double>(pw + tw) * l.cin /
                    b.bytes_per_cycle;
        }
      }
      bytes = in_bytes + out_bytes + static_cast<double>(l.weight_bytes);
      break;
    }
    case OpType::kFullyConnected: {
      p.macs = int64_t{l.cin} * l.cout;
      const int64_t iters = ceil_div(l.cout, t.fc_rows) * ceil_div(l.cin, t.fc_inputs);
      p.tile_macs = iters * t.fc_rows * t.fc_inputs;
      cycles = static_cast<double>(iters) * t.fc_cycles;
      bytes = static_cast<double>(l.cin) * l.in_bytes_per_elem + out_bytes +
              static_cast<double>(l.weight_bytes);
      break;
    }
    case OpType::kConcat:
    case OpType::kReshape:
      break;  // views: the planner aliases them (zero-copy), no work
    case OpType::kCrop:
    case OpType::kResizeNearest:
      cycles = out_bytes / b.bytes_per_cycle;
      bytes = 2 * out_bytes;
      break;
    case OpType::kSoftmax:
    case OpType::kSoftArgmin:
      cycles = static_cast<double>(l.h) * l.w * l.cin * b.softmax_cycles;
      bytes = in_bytes + out_bytes;
      break;
    case OpType::kAdd:
      cycles = out_elems * l.inputs * b.elementwise_cycles;
      bytes = in_bytes * l.inputs + out_bytes;
      break;
    default:  // quantize, dequantize, abs_tanh: one pass over the elements
      cycles = std::max(out_elems, static_cast<double>(l.h) * l.w * l.cin) * b.elementwise_cycles;
      bytes = in_bytes + out_bytes;
      break;
  }
  // The pool: the slowest worker's share of the units (the engine's fixed split gives worker
  // w units [n*w/W, n*(w+1)/W)), DRAM shared by the workers, one barrier per threaded op.
  int64_t units = 1;
  if (l.op == OpType::kConv2d || l.op == OpType::kTConv2d) units = std::max<int64_t>(1, l.ho);
  if (l.op == OpType::kFullyConnected) units = std::max<int64_t>(1, ceil_div(l.cout, 16));
  const int64_t workers = std::min<int64_t>(std::max(1, b.threads), units);
  const double share = static_cast<double>(ceil_div(units, workers)) / static_cast<double>(units);
  const double gbs =
      std::min(b.dram_gbs * static_cast<double>(workers), std::max(b.dram_gbs, b.dram_total_gbs));
  p.compute_ms = ms_of(cycles * share, b) / speedup_of(b, p.kernel_class);
  p.memory_ms = bytes / (gbs * 1e6);
  p.ms = std::max(p.compute_ms, p.memory_ms) + (workers > 1 ? b.barrier_us * 1e-3 : 0.0);
  return p;
}

NetProjection project_layers(const std::string& name, const std::vector<LayerShape>& layers,
                             const Board& board) {
  NetProjection n;
  n.name = name;
  for (const LayerShape& l : layers) {
    n.ops.push_back(project_layer(l, board));
    n.macs += n.ops.back().macs;
    n.ms += n.ops.back().ms;
  }
  return n;
}

Status layers_of_model(const ModelView& m, bool as_int8, std::vector<LayerShape>* out,
                       std::string* error) {
  out->clear();
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo op = m.op(i);
    if (op.num_inputs < 1 || op.num_outputs < 1) {
      *error = std::string("op ") + op.name + ": no inputs or outputs";
      return Status::kInvalidArgument;
    }
    const TensorInfo x = m.tensor(op.inputs[0]);
    const TensorInfo y = m.tensor(op.outputs[0]);
    const TensorView xv = x.view(), yv = y.view();
    LayerShape l;
    l.op = op.type;
    l.name = op.name;
    l.h = xv.h;
    l.w = xv.w;
    l.cin = xv.c;
    l.ho = yv.h;
    l.wo = yv.w;
    l.cout = yv.c;
    l.in_bytes_per_elem = as_int8 ? 1 : static_cast<int32_t>(dtype_size(x.dtype));
    l.out_bytes_per_elem = as_int8 ? 1 : static_cast<int32_t>(dtype_size(y.dtype));
    if (op_has_weights(op.type)) {
      if (op.num_inputs < 3) {
        *error = std::string("op ") + op.name + ": missing weights or bias";
        return Status::kInvalidArgument;
      }
      const TensorInfo wt = m.tensor(op.inputs[1]);
      if (wt.rank != 4) {
        *error = std::string("op ") + op.name + ": weights are not [Cout, kh, kw, Cin]";
        return Status::kInvalidArgument;
      }
      if (as_int8) {
        // int8 weights, int32 bias and the [Cout, 4] requant table of the int8 model.
        l.weight_bytes = wt.elements() + int64_t{wt.dims[0]} * 20;
      } else {
        for (int32_t k = 1; k < op.num_inputs; ++k) {
          const TensorInfo c = m.tensor(op.inputs[k]);
          if (c.is_constant) l.weight_bytes += static_cast<int64_t>(c.data_bytes);
        }
      }
      if (op.type == OpType::kFullyConnected) {
        l.cin = wt.dims[3];
        l.h = l.w = 1;
      } else {
        l.kh = wt.dims[1];
        l.kw = wt.dims[2];
        l.sh = std::max(1, op.attrs[attr::kStrideH]);
        l.sw = std::max(1, op.attrs[attr::kStrideW]);
      }
    } else if (op.type == OpType::kAdd) {
      l.inputs = 0;
      for (int32_t k = 0; k < op.num_inputs; ++k) {
        l.inputs += m.tensor(op.inputs[k]).is_constant ? 0 : 1;  // s8: the rescale table
      }
    }
    out->push_back(l);
  }
  return Status::kOk;
}

Status project_model(const std::string& name, const ModelView& model, bool as_int8,
                     const Board& board, NetProjection* out, std::string* error) {
  std::vector<LayerShape> layers;
  DEEPTAM_RETURN_IF_ERROR(layers_of_model(model, as_int8, &layers, error));
  *out = project_layers(name, layers, board);
  // The nominal MACs agree with model_stats (the count `deeptam info` prints).
  out->macs = model_stats(model).macs;
  return Status::kOk;
}

int64_t cost_volume_mac_eq(int32_t labels, int32_t width, int32_t height, int32_t frames) {
  return int64_t{34} * labels * width * height * frames;
}

double cost_volume_ms(const Board& b, int32_t labels, int32_t width, int32_t height,
                      int32_t frames) {
  // With W workers each computes a band of ceil(h / W) rows and samples the row above and
  // below its band again (cost_volume_s8).
  const int64_t workers = std::min<int64_t>(std::max(1, b.threads), std::max(1, height));
  const int64_t rows = ceil_div(height, workers);
  const double row_pixels = static_cast<double>(labels) * width * frames;
  const double cycles = row_pixels * (static_cast<double>(rows) *
                                          (b.cost_volume_row_cycles + b.cost_volume_rest_cycles) +
                                      (workers > 1 ? 2.0 * b.cost_volume_row_cycles : 0.0));
  return ms_of(cycles, b) / speedup_of(b, "cost_volume");
}

double tracking_input_share(int32_t threads) {
  // Shares of one level's input work (callgrind, level 3, one thread): the key image and depth
  // decimations and the 1.2·depth plane (0.04) run on the calling thread; the projections
  // (0.17), the z-buffers and splatting (0.68), the current image's decimation and the packing
  // split by rows over the workers (lib/geometry/tracking_input.cc). Each band of a rendering
  // scans every source's projection: that extra scan per worker is not priced.
  const double serial = 0.04;
  return serial + (1.0 - serial) / std::max(1, threads);
}

double tracking_input_ms(const Board& b, int32_t width, int32_t height, int32_t levels) {
  // Level 3 is the frame, each coarser level a quarter of the one above.
  const double shares[3] = {0.0625, 0.25, 1.0};
  const int32_t n = std::min(3, std::max(1, levels));
  double pixels = 0;
  for (int32_t l = 0; l < n; ++l) pixels += shares[l] * static_cast<double>(width) * height;
  // Per level: the pool run and the two barriers between its phases.
  const double barriers = b.threads > 1 ? 3 * n * b.barrier_us * 1e-3 : 0.0;
  return ms_of(pixels * b.tracking_input_cycles * tracking_input_share(b.threads), b) /
             speedup_of(b, "tracking_input") +
         barriers;
}

TrackingProjection project_tracking(const NetProjection levels[3], const Board& board,
                                    int32_t width, int32_t height, int32_t iterations,
                                    int32_t levels_run) {
  TrackingProjection t;
  t.iterations = std::max(1, iterations);
  t.levels_run = std::min(3, std::max(1, levels_run));
  double nets = 0;
  for (int l = 0; l < 3; ++l) {
    t.levels[l] = levels[l];
    if (l < t.levels_run) nets += levels[l].ms;
  }
  t.input_ms = tracking_input_ms(board, width, height, t.levels_run);
  t.ms = t.iterations * (nets + t.input_ms);
  return t;
}

KeyframeProjection project_keyframe(const NetProjection& fb, const NetProjection& nb,
                                    const NetProjection& refine, const Board& board,
                                    int32_t nb_iterations, int32_t cost_volumes, int32_t labels,
                                    int32_t cv_width, int32_t cv_height, int32_t frames) {
  KeyframeProjection k;
  k.fb = fb;
  k.nb = nb;
  k.refine = refine;
  k.nb_iterations = nb_iterations;
  k.cost_volumes = cost_volumes;
  k.cost_volume_ms =
      cost_volumes * cost_volume_ms(board, labels, cv_width, cv_height, std::max(1, frames));
  k.ms = fb.ms + nb_iterations * (nb.ms + refine.ms) + k.cost_volume_ms;
  return k;
}

bool RealTimeReplay::arrives(int64_t n) {
  now_ms_ = static_cast<double>(n) * period_ms_;
  ++frames_;
  // A small tolerance: a board that finishes exactly at the next arrival takes that frame.
  if (now_ms_ + 1e-9 < busy_until_ms_) {
    ++dropped_;
    return false;
  }
  return true;
}

void RealTimeReplay::processed(double ms) {
  busy_until_ms_ = now_ms_ + ms;
  latency_sum_ += ms;
  max_latency_ = std::max(max_latency_, ms);
}

double RealTimeReplay::mean_latency_ms() const {
  const int64_t n = processed_frames();
  return n > 0 ? latency_sum_ / static_cast<double>(n) : 0.0;
}

double RealTimeReplay::fps() const {
  return frames_ > 0 ? static_cast<double>(processed_frames()) * 1000.0 /
                           (static_cast<double>(frames_) * period_ms_)
                     : 0.0;
}

}  // namespace perf
}  // namespace deeptam
