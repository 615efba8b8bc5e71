// Counts heap allocations in a test executable by interposing malloc, calloc, realloc and the
// aligned allocators (glibc: the originals are __libc_malloc etc.; operator new, also the
// aligned one, goes through them). The definitions
// below are not inline: include this header in exactly one source file of an executable.
#pragma once

#include <cstddef>

#if defined(__SANITIZE_ADDRESS__)
#define CABLEROBOT_SANITIZED_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CABLEROBOT_SANITIZED_ALLOCATOR 1
#endif
#endif

#ifdef CABLEROBOT_SANITIZED_ALLOCATOR
// Under AddressSanitizer (scripts/sanitize.sh) malloc is ASan's: interposing it with
// __libc_malloc breaks ASan, and counts there would not be the release build's anyway. The
// counting tests run in the plain build; here the executable only lists its tests (so that
// ctest's discovery works) and skips them if run; scripts/sanitize.sh excludes them.
#include <gtest/gtest.h>

namespace cablerobot_test_allocations {
bool counting = false;
long allocations = 0;
class SkipUnderSanitizer : public ::testing::Environment {
 public:
  void SetUp() override { GTEST_SKIP() << "allocation counting is off under AddressSanitizer"; }
};
::testing::Environment* const skip_environment =
    ::testing::AddGlobalTestEnvironment(new SkipUnderSanitizer);
}  // namespace cablerobot_test_allocations
#else
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace cablerobot_test_allocations {
bool counting = false;
long allocations = 0;
}  // namespace cablerobot_test_allocations

extern "C" void* malloc(std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* pointer, std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  return __libc_realloc(pointer, size);
}

extern "C" void* memalign(std::size_t alignment, std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  return __libc_memalign(alignment, size);
}
extern "C" void* aligned_alloc(std::size_t alignment, std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  return __libc_memalign(alignment, size);
}
extern "C" int posix_memalign(void** pointer, std::size_t alignment, std::size_t size) {
  if (cablerobot_test_allocations::counting) ++cablerobot_test_allocations::allocations;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *pointer = p;
  return 0;
}

#endif  // CABLEROBOT_SANITIZED_ALLOCATOR

/// Counts the allocations made while it is alive (one at a time).
class CountAllocations {
 public:
  CountAllocations() {
    cablerobot_test_allocations::allocations = 0;
    cablerobot_test_allocations::counting = true;
  }
  ~CountAllocations() { cablerobot_test_allocations::counting = false; }
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  long count() const { return cablerobot_test_allocations::allocations; }
};
