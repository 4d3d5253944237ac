// Op-specific validation of a .dtq model: dtypes, ranks, shapes and attributes of one op against
// the semantics of its op file (lib/ops/<op>.cc). Called by ModelView::parse for every op.
#ifndef DEEPTAM_LIB_CORE_OP_VALIDATE_H_
#define DEEPTAM_LIB_CORE_OP_VALIDATE_H_

#include <cstdint>

#include "deeptam/error.h"
#include "deeptam/model.h"
#include "deeptam/status.h"

namespace deeptam {
namespace internal {

/// Checks op `index` (already decoded into `op`) of `model`. Preconditions: every tensor record
/// and the op's type, slot counts and tensor ids are already validated, so model.tensor(id) is
/// safe for every id in `op`. Returns kOk, or kModelCorrupt with a message in `err` (which must
/// not be null) of the form "op 3 'conv1y' (conv2d): <what is wrong>".
/// `table_memo` (kMaxTensors bits, may be null) remembers constant tables whose values were
/// already scanned, so a hostile file cannot make many ops rescan one huge table; the parser
/// passes its "defined" bitset, in which constants' bits are otherwise never set.
Status validate_op(const ModelView& model, int32_t index, const OpInfo& op, ErrorInfo* err,
                   uint64_t* table_memo = nullptr);

}  // namespace internal
}  // namespace deeptam

#endif  // DEEPTAM_LIB_CORE_OP_VALIDATE_H_
