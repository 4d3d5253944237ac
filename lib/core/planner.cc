#include "lib/core/planner.h"

#include <cstring>

#include "lib/core/model_lookup.h"

namespace deeptam {
namespace internal {
namespace {

bool same_quant(const QuantParams& a, const QuantParams& b) {
  if (a.count != b.count) return false;
  if (a.count == 0) return true;
  if (a.count != 1) return false;  // per-channel activations are never aliased
  return a.scale[0] == b.scale[0] && a.zero_point[0] == b.zero_point[0];
}

KernelDomain domain_of(const TensorView& in0, const TensorView& out0) {
  return in0.dtype == DType::kF32 && out0.dtype == DType::kF32 ? KernelDomain::kF32
                                                               : KernelDomain::kS8;
}

bool entry_allowed(const KernelEntry& e, IsaSet isa, const EngineOptions& options) {
  if (e.isa == Isa::kReference) return true;
  if (!isa.contains(e.isa)) return false;
  return !options.force_isa || e.isa == options.forced;
}

}  // namespace

KernelCall op_call(const OpInfo& op, const TensorView* in, const TensorView* out) {
  KernelCall call;
  call.inputs = in;
  call.num_inputs = op.num_inputs;
  call.outputs = out;
  call.num_outputs = op.num_outputs;
  call.attrs = op.attrs;
  return call;
}

const KernelEntry* choose_entry(const KernelList& list, IsaSet isa, const EngineOptions& options,
                                const KernelCall& call) {
  for (int32_t e = 0; e < list.count; ++e) {
    const KernelEntry& entry = list.entries[e];
    if (entry_allowed(entry, isa, options) && entry.supports(call)) return &entry;
  }
  return nullptr;
}

namespace {

// Storage and io index of graph inputs/outputs and constants.
void classify(const ModelView& model, Plan* plan) {
  for (int32_t t = 0; t < plan->num_tensors; ++t) {
    PlanTensor& pt = plan->tensors[t];
    pt = PlanTensor{};
    pt.storage = model.tensor(t).is_constant ? Storage::kConstant : Storage::kArena;
  }
  for (int32_t i = 0; i < model.num_inputs(); ++i) {
    PlanTensor& pt = plan->tensors[model.input(i)];
    pt.storage = Storage::kInput;
    pt.io_index = i;
  }
  for (int32_t i = 0; i < model.num_outputs(); ++i) {
    PlanTensor& pt = plan->tensors[model.output(i)];
    pt.storage = Storage::kOutput;
    pt.io_index = i;
  }
}

// Zero-copy ops: a reshape becomes a view of its input; a concat whose inputs are all
// intermediate, distinct, unaliased and share its dtype and quantization has its producers
// write straight into channel slices of its output.
void alias(const ModelView& model, const EngineOptions& options, Plan* plan) {
  for (int32_t i = 0; options.zero_copy && i < plan->num_ops; ++i) {
    const OpInfo op = model.op(i);
    PlanOp& po = plan->ops[i];
    if (op.type == OpType::kReshape) {
      const int32_t x = op.inputs[0], y = op.outputs[0];
      PlanTensor& px = plan->tensors[x];
      PlanTensor& py = plan->tensors[y];
      // x must be contiguous (not a slice); y must not need a buffer of its own (graph output).
      if (py.storage == Storage::kArena && px.storage != Storage::kConstant && !px.is_slice &&
          model.tensor(x).dtype == model.tensor(y).dtype) {
        py.parent = x;
        py.offset_in_parent = 0;
        px.has_views = true;
        po.elided = true;
      }
      continue;
    }
    if (op.type != OpType::kConcat) continue;
    const int32_t y = op.outputs[0];
    const TensorInfo ty = model.tensor(y);
    bool ok = plan->tensors[y].storage != Storage::kConstant;
    for (int32_t k = 0; ok && k < op.num_inputs; ++k) {
      const int32_t x = op.inputs[k];
      const PlanTensor& px = plan->tensors[x];
      const TensorInfo tx = model.tensor(x);
      // Graph inputs live in caller memory and reshape views already belong to another tensor.
      ok = px.storage == Storage::kArena && px.parent < 0 && !px.has_views &&
           tx.dtype == ty.dtype && same_quant(tx.quant, ty.quant);
      for (int32_t j = 0; ok && j < k; ++j) ok = op.inputs[j] != x;
    }
    if (!ok) continue;
    int64_t channel = 0;
    for (int32_t k = 0; k < op.num_inputs; ++k) {
      PlanTensor& px = plan->tensors[op.inputs[k]];
      px.parent = y;
      px.offset_in_parent = channel * static_cast<int64_t>(dtype_size(ty.dtype));
      px.is_slice = true;
      channel += model.tensor(op.inputs[k]).view().c;
    }
    po.elided = true;
  }
  // Resolve roots, byte offsets and pixel strides (a slice strides by its root's channels).
  for (int32_t t = 0; t < plan->num_tensors; ++t) {
    PlanTensor& pt = plan->tensors[t];
    int32_t r = t;
    int64_t off = 0;
    for (int guard = 0; plan->tensors[r].parent >= 0 && guard < kMaxPlanTensors; ++guard) {
      off += plan->tensors[r].offset_in_parent;
      r = plan->tensors[r].parent;
    }
    pt.root = r;
    pt.offset_in_root = off;
    pt.pixel_stride = pt.is_slice ? model.tensor(r).view().c : model.tensor(t).view().c;
    if (r != t) {
      pt.storage = plan->tensors[r].storage;
      pt.io_index = plan->tensors[r].io_index;
    }
  }
}

// Lifetimes of arena roots (first and last op touching any tensor of the root).
void lifetimes(const ModelView& model, Plan* plan) {
  for (int32_t i = 0; i < plan->num_ops; ++i) {
    const OpInfo op = model.op(i);
    auto touch = [&](int32_t t) {
      PlanTensor& root = plan->tensors[plan->tensors[t].root];
      if (root.first < 0) root.first = i;
      root.last = i;
    };
    for (int32_t k = 0; k < op.num_inputs; ++k) touch(op.inputs[k]);
    for (int32_t k = 0; k < op.num_outputs; ++k) touch(op.outputs[k]);
  }
  for (int32_t t = 0; t < plan->num_tensors; ++t) {
    PlanTensor& pt = plan->tensors[t];
    if (pt.root == t && pt.storage == Storage::kArena && pt.first >= 0) {
      const TensorInfo ti = model.tensor(t);
      pt.bytes = static_cast<size_t>(ti.elements()) * dtype_size(ti.dtype);
    }
  }
}

Status choose_kernels(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                      const EngineOptions& options, Plan* plan, ErrorInfo* err) {
  TensorView in[kMaxOpInputs];
  TensorView out[kMaxOpOutputs];
  for (int32_t i = 0; i < plan->num_ops; ++i) {
    const OpInfo op = model.op(i);
    PlanOp& po = plan->ops[i];
    if (po.elided) continue;
    for (int32_t k = 0; k < op.num_inputs; ++k) in[k] = planned_view(model, *plan, op.inputs[k]);
    for (int32_t k = 0; k < op.num_outputs; ++k) {
      out[k] = planned_view(model, *plan, op.outputs[k]);
    }
    const KernelCall call = op_call(op, in, out);
    const KernelList& list = kernels.list(op.type, domain_of(in[0], out[0]));
    po.kernel = choose_entry(list, isa, options, call);
    if (po.kernel == nullptr) {
      if (err != nullptr) {
        static_cast<void>(err->set(
            Status::kUnsupported, "op %d '%s' (%s, %s -> %s): no kernel supports it", i, op.name,
            op_type_name(op.type), dtype_name(in[0].dtype), dtype_name(out[0].dtype)));
      }
      return Status::kUnsupported;
    }
    const size_t workspace = po.kernel->workspace(call);
    po.tiles = po.kernel->tiles != nullptr ? po.kernel->tiles(call) : 1;
    if (po.tiles < 1) po.tiles = 1;
    po.workers = po.tiles < options.threads ? po.tiles : options.threads;
    // Each worker of a tiled op gets its own workspace, so the bytes are exact per thread count.
    po.workspace_stride = po.workers > 1 ? arena_align_up(workspace) : workspace;
    po.workspace_bytes = po.workspace_stride * static_cast<size_t>(po.workers);
    if (po.kernel->pack_bytes != nullptr && po.kernel->pack != nullptr) {
      po.pack_bytes = po.kernel->pack_bytes(call);
    }
  }
  return Status::kOk;
}

// One planned buffer: an arena root tensor or an op workspace.
struct Buffer {
  size_t bytes;
  int32_t first, last;
  int64_t* offset;
};

void place(Plan* plan, Buffer* buffers, int32_t n) {
  // Greedy by size (largest first; ties by index for determinism): lowest aligned offset that
  // does not overlap an already placed buffer with an overlapping lifetime.
  for (int32_t i = 1; i < n; ++i) {  // insertion sort, stable, n is small
    Buffer b = buffers[i];
    int32_t j = i - 1;
    while (j >= 0 && buffers[j].bytes < b.bytes) {
      buffers[j + 1] = buffers[j];
      --j;
    }
    buffers[j + 1] = b;
  }
  size_t high = 0;
  for (int32_t i = 0; i < n; ++i) {
    Buffer& b = buffers[i];
    size_t offset = 0;
    for (bool moved = true; moved;) {
      moved = false;
      for (int32_t j = 0; j < i; ++j) {
        const Buffer& p = buffers[j];
        if (p.last < b.first || b.last < p.first) continue;
        const size_t p_begin = static_cast<size_t>(*p.offset);
        const size_t p_end = p_begin + p.bytes;
        if (offset < p_end && p_begin < offset + b.bytes) {
          offset = arena_align_up(p_end);
          moved = true;
        }
      }
    }
    *b.offset = static_cast<int64_t>(offset);
    if (offset + b.bytes > high) high = offset + b.bytes;
  }
  plan->req.scratch_bytes = high;
}

}  // namespace

TensorView planned_view(const ModelView& model, const Plan& plan, int32_t t) {
  const TensorInfo ti = model.tensor(t);
  TensorView v = ti.view();
  v.pixel_stride = plan.tensors[t].pixel_stride;
  v.data = ti.is_constant ? const_cast<void*>(ti.data) : nullptr;
  return v;
}

Status make_plan(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                 const EngineOptions& options, Plan* plan, ErrorInfo* err) {
  if (model.num_tensors() > kMaxPlanTensors || model.num_ops() > kMaxPlanOps) {
    if (err != nullptr) {
      static_cast<void>(err->set(
          Status::kUnsupported, "model has %d tensors and %d ops; the planner holds %d and %d",
          model.num_tensors(), model.num_ops(), kMaxPlanTensors, kMaxPlanOps));
    }
    return Status::kUnsupported;
  }
  if (options.threads < 1 || options.threads > kMaxThreads) {
    if (err != nullptr) {
      static_cast<void>(err->set(Status::kInvalidArgument,
                                 "EngineOptions::threads is %d; it must be 1..%d", options.threads,
                                 kMaxThreads));
    }
    return Status::kInvalidArgument;
  }
  plan->num_tensors = model.num_tensors();
  plan->num_ops = model.num_ops();
  plan->req = ArenaRequirements{};
  for (int32_t i = 0; i < plan->num_ops; ++i) plan->ops[i] = PlanOp{};
  classify(model, plan);
  alias(model, options, plan);
  DEEPTAM_RETURN_IF_ERROR(choose_kernels(model, kernels, isa, options, plan, err));
  lifetimes(model, plan);

  // Buffers: arena roots, then workspaces (a fixed local array, bounded by tensors + ops).
  static_assert(kMaxPlanTensors + kMaxPlanOps <= 2048, "buffer array bound");
  Buffer buffers[kMaxPlanTensors + kMaxPlanOps];
  int32_t n = 0;
  for (int32_t t = 0; t < plan->num_tensors; ++t) {
    PlanTensor& pt = plan->tensors[t];
    if (pt.root == t && pt.storage == Storage::kArena && pt.first >= 0 && pt.bytes > 0) {
      buffers[n++] = Buffer{pt.bytes, pt.first, pt.last, &pt.offset};
    }
  }
  for (int32_t i = 0; i < plan->num_ops; ++i) {
    PlanOp& po = plan->ops[i];
    if (po.workspace_bytes > 0)
      buffers[n++] = Buffer{po.workspace_bytes, i, i, &po.workspace_offset};
  }
  // Live lower bound: max over ops of the bytes alive at that op.
  size_t lower = 0;
  for (int32_t i = 0; i < plan->num_ops; ++i) {
    size_t live = 0;
    for (int32_t b = 0; b < n; ++b) {
      if (buffers[b].first <= i && i <= buffers[b].last) live += buffers[b].bytes;
    }
    if (live > lower) lower = live;
  }
  place(plan, buffers, n);

  ArenaRequirements& req = plan->req;
  // Persistent region: bookkeeping, then each kernel's packed weights (64-byte aligned).
  size_t persistent =
      arena_align_up(persistent_bytes(plan->num_tensors, plan->num_ops, options.threads));
  for (int32_t i = 0; i < plan->num_ops; ++i) {
    PlanOp& po = plan->ops[i];
    if (po.pack_bytes == 0) continue;
    po.pack_offset = static_cast<int64_t>(persistent);
    persistent += arena_align_up(po.pack_bytes);
    req.packed_bytes += arena_align_up(po.pack_bytes);
  }
  req.persistent_bytes = persistent;
  req.total_bytes = req.persistent_bytes + req.scratch_bytes;
  req.init_peak_bytes = req.total_bytes;
  req.alignment = kArenaAlign;
  req.live_lower_bound_bytes = lower;
  req.num_buffers = n;
  for (int32_t i = 0; i < plan->num_ops; ++i) req.num_elided_ops += plan->ops[i].elided ? 1 : 0;
  return Status::kOk;
}

}  // namespace internal
}  // namespace deeptam
