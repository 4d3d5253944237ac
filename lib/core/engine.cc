#include "deeptam/engine.h"

#include <cstring>
#include <new>

#include "lib/core/planner.h"

namespace deeptam {

using internal::Plan;
using internal::Storage;

// Bookkeeping kept in the arena's persistent region.
struct Engine::TensorSlot {
  TensorView view;  // data resolved at init (arena, constants) or per run (graph IO)
  int64_t offset_in_root;
  Storage storage;
  int32_t io_index;
};

struct Engine::OpPlan {
  OpInfo op;
  const KernelEntry* kernel;  // null when elided
  void* workspace;
  size_t workspace_bytes;
  const void* packed;  // the kernel's init-time packed weights, or null
};

namespace internal {
size_t persistent_bytes(int32_t num_tensors, int32_t num_ops) {
  const size_t slots = (sizeof(Engine::TensorSlot) * static_cast<size_t>(num_tensors) + 63) & ~size_t{63};
  return slots + sizeof(Engine::OpPlan) * static_cast<size_t>(num_ops);
}
}  // namespace internal

namespace {

IsaSet usable_isa(const KernelTable& kernels, IsaSet isa, const EngineOptions& options) {
  return IsaSet(isa.bits() & kernels.compiled.bits() & options.allowed.bits())
      .with(Isa::kReference);
}

Status check_forced(const KernelTable& kernels, IsaSet isa, const EngineOptions& options,
                    ErrorInfo* err) {
  if (!options.force_isa || options.forced == Isa::kReference) return Status::kOk;
  if (!isa.contains(options.forced) || !kernels.compiled.contains(options.forced)) {
    if (err != nullptr) {
      static_cast<void>(err->set(Status::kUnsupported, "forced ISA %s is not %s", isa_name(options.forced),
               kernels.compiled.contains(options.forced) ? "supported by this CPU"
                                                         : "compiled into this build"));
    }
    return Status::kUnsupported;
  }
  return Status::kOk;
}

}  // namespace

Status required_arena_bytes(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                            const EngineOptions& options, ArenaRequirements* out,
                            ErrorInfo* err) {
  DEEPTAM_RETURN_IF_ERROR(check_forced(kernels, isa, options, err));
  // Planning state lives on the stack (about 80 KiB), never in the heap.
  Plan plan;
  DEEPTAM_RETURN_IF_ERROR(
      internal::make_plan(model, kernels, usable_isa(kernels, isa, options), options, &plan, err));
  *out = plan.req;
  return Status::kOk;
}

Status Engine::init(const ModelView& model, const KernelTable& kernels, ByteSpan arena,
                    const EngineOptions& options) {
  ready_ = false;
  error_.clear();
  error_op_ = -1;
  const IsaSet host = kernels.runnable;
  DEEPTAM_RETURN_IF_ERROR(check_forced(kernels, host, options, &error_));
  if ((reinterpret_cast<uintptr_t>(arena.data) & 63u) != 0 || arena.data == nullptr) {
    return error_.set(Status::kMisaligned, "arena at %p is not 64-byte aligned", arena.data);
  }
  Plan plan;
  DEEPTAM_RETURN_IF_ERROR(internal::make_plan(model, kernels, usable_isa(kernels, host, options),
                                              options, &plan, &error_));
  if (arena.bytes < plan.req.total_bytes) {
    return error_.set(Status::kArenaTooSmall, "arena has %zu bytes, the model needs %zu (%zu more)",
                      arena.bytes, plan.req.total_bytes, plan.req.total_bytes - arena.bytes);
  }
  // Nothing was written before this point.
  model_ = &model;
  kernels_ = &kernels;
  arena_ = static_cast<uint8_t*>(arena.data);
  num_tensors_ = model.num_tensors();
  num_ops_ = model.num_ops();
  req_ = plan.req;
  slots_ = reinterpret_cast<TensorSlot*>(arena_);
  const size_t slot_bytes =
      (sizeof(TensorSlot) * static_cast<size_t>(num_tensors_) + 63) & ~size_t{63};
  plans_ = reinterpret_cast<OpPlan*>(arena_ + slot_bytes);
  uint8_t* scratch = arena_ + req_.persistent_bytes;

  for (int32_t t = 0; t < num_tensors_; ++t) {
    const internal::PlanTensor& pt = plan.tensors[t];
    TensorSlot* slot = new (&slots_[t]) TensorSlot{};
    slot->view = internal::planned_view(model, plan, t);
    slot->offset_in_root = pt.offset_in_root;
    slot->storage = pt.storage;
    slot->io_index = pt.io_index;
    if (pt.storage == Storage::kArena) {
      const internal::PlanTensor& root = plan.tensors[pt.root];
      slot->view.data = root.offset >= 0 ? scratch + root.offset + pt.offset_in_root : nullptr;
    }
  }
  for (int32_t i = 0; i < num_ops_; ++i) {
    const internal::PlanOp& po = plan.ops[i];
    OpPlan* p = new (&plans_[i]) OpPlan{};
    p->op = model.op(i);
    p->kernel = po.elided ? nullptr : po.kernel;
    p->workspace = po.workspace_offset >= 0 ? scratch + po.workspace_offset : nullptr;
    p->workspace_bytes = po.workspace_bytes;
    p->packed = nullptr;
    if (po.pack_offset >= 0) {
      void* dst = arena_ + po.pack_offset;
      TensorView in[kMaxOpInputs];
      TensorView out[kMaxOpOutputs];
      KernelCall call = make_call(p->op, in, out);
      const Status s = po.kernel->pack(call, dst);
      if (s != Status::kOk) {
        error_op_ = i;
        return error_.set(s, "op %d '%s': kernel %s could not pack its weights", i, p->op.name,
                          po.kernel->name);
      }
      p->packed = dst;
    }
  }
  ready_ = true;
  return Status::kOk;
}

Status Engine::run(const ConstByteSpan* inputs, int32_t num_inputs, const ByteSpan* outputs,
                   int32_t num_outputs) {
  error_op_ = -1;
  if (!ready_) return error_.set(Status::kInvalidArgument, "run() before a successful init()");
  if (num_inputs != model_->num_inputs() || num_outputs != model_->num_outputs()) {
    return error_.set(Status::kInvalidArgument, "run() got %d inputs and %d outputs, model has %d and %d",
                      num_inputs, num_outputs, model_->num_inputs(), model_->num_outputs());
  }
  for (int32_t i = 0; i < num_inputs; ++i) {
    if (inputs[i].data == nullptr || inputs[i].bytes != input_bytes(i)) {
      return error_.set(Status::kInvalidArgument, "input %d: %zu bytes given, %zu expected", i,
                        inputs[i].bytes, input_bytes(i));
    }
  }
  for (int32_t i = 0; i < num_outputs; ++i) {
    if (outputs[i].data == nullptr || outputs[i].bytes != output_bytes(i)) {
      return error_.set(Status::kInvalidArgument, "output %d: %zu bytes given, %zu expected", i,
                        outputs[i].bytes, output_bytes(i));
    }
  }
  // Graph IO lives in caller memory: point its tensors (and views aliasing them) there.
  for (int32_t t = 0; t < num_tensors_; ++t) {
    TensorSlot& s = slots_[t];
    if (s.storage == Storage::kInput) {
      s.view.data = const_cast<uint8_t*>(static_cast<const uint8_t*>(inputs[s.io_index].data)) +
                    s.offset_in_root;
    } else if (s.storage == Storage::kOutput) {
      s.view.data = static_cast<uint8_t*>(outputs[s.io_index].data) + s.offset_in_root;
    }
  }
  TensorView in[kMaxOpInputs];
  TensorView out[kMaxOpOutputs];
  for (int32_t i = 0; i < num_ops_; ++i) {
    const OpPlan& p = plans_[i];
    if (p.kernel == nullptr) continue;  // elided: zero-copy concat or reshape view
    KernelCall call = make_call(p.op, in, out);
    call.workspace = p.workspace;
    call.workspace_bytes = p.workspace_bytes;
    call.packed = p.packed;
    const Status s = p.kernel->run(call);
    if (s != Status::kOk) {
      error_op_ = i;
      return error_.set(s, "op %d '%s' (%s): kernel %s failed: %s", i, p.op.name,
                        op_type_name(p.op.type), p.kernel->name, status_string(s));
    }
  }
  return Status::kOk;
}

KernelCall Engine::make_call(const OpInfo& op, TensorView* in, TensorView* out) const {
  for (int32_t k = 0; k < op.num_inputs; ++k) in[k] = slots_[op.inputs[k]].view;
  for (int32_t k = 0; k < op.num_outputs; ++k) out[k] = slots_[op.outputs[k]].view;
  KernelCall call;
  call.inputs = in;
  call.num_inputs = op.num_inputs;
  call.outputs = out;
  call.num_outputs = op.num_outputs;
  call.attrs = op.attrs;
  return call;
}

TensorView Engine::input_view(int32_t i) const {
  TensorView v = slots_[model_->input(i)].view;
  v.data = nullptr;
  return v;
}

TensorView Engine::output_view(int32_t i) const {
  TensorView v = slots_[model_->output(i)].view;
  v.data = nullptr;
  return v;
}

size_t Engine::input_bytes(int32_t i) const {
  return static_cast<size_t>(input_view(i).elements()) * dtype_size(input_view(i).dtype);
}

size_t Engine::output_bytes(int32_t i) const {
  return static_cast<size_t>(output_view(i).elements()) * dtype_size(output_view(i).dtype);
}

const char* Engine::kernel_name(int32_t op) const {
  if (!ready_ || op < 0 || op >= num_ops_) return "";
  return plans_[op].kernel != nullptr ? plans_[op].kernel->name : "(elided)";
}

TensorView Engine::tensor_view(int32_t t) const { return slots_[t].view; }

}  // namespace deeptam
