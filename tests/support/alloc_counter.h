// Counts heap allocations of the whole process (malloc family and operator new), for tests
// that prove "no heap after init". Inactive under sanitizers, which own malloc.
#ifndef DEEPTAM_TESTS_SUPPORT_ALLOC_COUNTER_H_
#define DEEPTAM_TESTS_SUPPORT_ALLOC_COUNTER_H_

#include <cstdint>

namespace deeptam {
namespace test {

/// True when the hooks are linked in and counting.
bool alloc_counter_active();
/// Allocations (malloc, calloc, realloc, aligned_alloc, posix_memalign, operator new) so far.
int64_t allocation_count();

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_ALLOC_COUNTER_H_
