#include "deeptam/engine.h"

#include <atomic>
#include <cstring>
#include <new>

#include "lib/core/model_lookup.h"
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
  void* workspace;            // worker w's is workspace + w * workspace_stride
  size_t workspace_stride;
  const void* packed;  // the kernel's init-time packed weights, or null
  int32_t tiles;
  int32_t workers;
};

// Shared by the workers of a threaded run(): the first failure, as ((op + 1) << 8) | status.
struct alignas(64) Engine::RunState {
  std::atomic<uint32_t> failure{0};
};

namespace {

using internal::arena_align_up;

size_t slot_bytes(int32_t num_tensors) {
  return arena_align_up(sizeof(Engine::TensorSlot) * static_cast<size_t>(num_tensors));
}

// Offset of the RunState in the persistent region (threads > 1 only).
size_t run_state_offset(int32_t num_tensors, int32_t num_ops) {
  return arena_align_up(slot_bytes(num_tensors) +
                        sizeof(Engine::OpPlan) * static_cast<size_t>(num_ops));
}

void engine_task(void* ctx, int32_t worker) { static_cast<Engine*>(ctx)->run_worker(worker); }

}  // namespace

namespace internal {
size_t persistent_bytes(int32_t num_tensors, int32_t num_ops, int32_t threads) {
  if (threads > 1) return run_state_offset(num_tensors, num_ops) + sizeof(Engine::RunState);
  return slot_bytes(num_tensors) + sizeof(Engine::OpPlan) * static_cast<size_t>(num_ops);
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
      static_cast<void>(
          err->set(Status::kUnsupported, "forced ISA %s is not %s", isa_name(options.forced),
                   kernels.compiled.contains(options.forced) ? "supported by this CPU"
                                                             : "compiled into this build"));
    }
    return Status::kUnsupported;
  }
  return Status::kOk;
}

}  // namespace

Status required_arena_bytes(const ModelView& model, const KernelTable& kernels, IsaSet isa,
                            const EngineOptions& options, ArenaRequirements* out, ErrorInfo* err) {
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
  if (options.threads > 1 &&
      (options.pool == nullptr || options.pool->num_threads() != options.threads)) {
    return error_.set(Status::kInvalidArgument, "EngineOptions::threads is %d but the pool %s",
                      options.threads,
                      options.pool == nullptr ? "is null" : "has a different thread count");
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
  plans_ = reinterpret_cast<OpPlan*>(arena_ + slot_bytes(num_tensors_));
  threads_ = options.threads;
  pool_ = threads_ > 1 ? options.pool : nullptr;
  run_state_ =
      threads_ > 1 ? new (arena_ + run_state_offset(num_tensors_, num_ops_)) RunState{} : nullptr;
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
    p->workspace_stride = po.workspace_stride;
    p->packed = nullptr;
    p->tiles = po.tiles;
    p->workers = po.elided ? 0 : po.workers;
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
    return error_.set(Status::kInvalidArgument,
                      "run() got %d inputs and %d outputs, model has %d and %d", num_inputs,
                      num_outputs, model_->num_inputs(), model_->num_outputs());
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
  int32_t failed_op = -1;
  Status failed = Status::kOk;
  if (threads_ > 1) {
    run_state_->failure.store(0, std::memory_order_relaxed);
    pool_->run(engine_task, this);
    const uint32_t f = run_state_->failure.load(std::memory_order_acquire);
    if (f != 0) {
      failed_op = static_cast<int32_t>(f >> 8) - 1;
      failed = static_cast<Status>(f & 0xffu);
    }
  } else {
    TensorView in[kMaxOpInputs];
    TensorView out[kMaxOpOutputs];
    for (int32_t i = 0; i < num_ops_ && failed == Status::kOk; ++i) {
      if (plans_[i].kernel == nullptr) continue;  // elided: zero-copy concat or reshape view
      failed = run_op(i, 0, in, out);
      failed_op = i;
    }
  }
  if (failed == Status::kOk) return Status::kOk;
  const OpPlan& p = plans_[failed_op];
  error_op_ = failed_op;
  return error_.set(failed, "op %d '%s' (%s): kernel %s failed: %s", failed_op, p.op.name,
                    op_type_name(p.op.type), p.kernel->name, status_string(failed));
}

Status Engine::run_op(int32_t i, int32_t worker, TensorView* in, TensorView* out) {
  const OpPlan& p = plans_[i];
  KernelCall call = make_call(p.op, in, out);
  call.workspace = p.workspace != nullptr ? static_cast<uint8_t*>(p.workspace) +
                                                static_cast<size_t>(worker) * p.workspace_stride
                                          : nullptr;
  call.workspace_bytes = p.workspace_stride;
  call.packed = p.packed;
  if (p.workers > 1) {  // the fixed split: worker w always gets the same units
    call.tile_begin = static_cast<int32_t>(int64_t{p.tiles} * worker / p.workers);
    call.tile_end = static_cast<int32_t>(int64_t{p.tiles} * (worker + 1) / p.workers);
  }
  return p.kernel->run(call);
}

void Engine::run_worker(int32_t worker) {
  TensorView in[kMaxOpInputs];
  TensorView out[kMaxOpOutputs];
  // A barrier is needed between two ops unless both run on worker 0 alone. Every worker takes
  // the same decisions from the plan, so all meet at the same barriers.
  bool started = false;
  bool shared_since_barrier = false;
  bool failed = false;
  for (int32_t i = 0; i < num_ops_; ++i) {
    const OpPlan& p = plans_[i];
    if (p.kernel == nullptr) continue;
    const bool shared = p.workers > 1;
    if (started && (shared || shared_since_barrier)) {
      pool_->barrier(worker);
      shared_since_barrier = false;
      if (run_state_->failure.load(std::memory_order_relaxed) != 0) return;
    }
    started = true;
    shared_since_barrier = shared_since_barrier || shared;
    if (failed || worker >= p.workers) continue;
    const Status s = run_op(i, worker, in, out);
    if (s != Status::kOk) {
      failed = true;  // skip to the next barrier, where every worker sees it and stops
      uint32_t none = 0;
      const uint32_t code = (static_cast<uint32_t>(i + 1) << 8) | static_cast<uint32_t>(s);
      run_state_->failure.compare_exchange_strong(none, code, std::memory_order_acq_rel);
    }
  }
}

KernelCall Engine::make_call(const OpInfo& op, TensorView* in, TensorView* out) const {
  for (int32_t k = 0; k < op.num_inputs; ++k) in[k] = slots_[op.inputs[k]].view;
  for (int32_t k = 0; k < op.num_outputs; ++k) out[k] = slots_[op.outputs[k]].view;
  return internal::op_call(op, in, out);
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

int32_t Engine::op_workers(int32_t op) const {
  if (!ready_ || op < 0 || op >= num_ops_) return 0;
  return plans_[op].workers;
}

}  // namespace deeptam
