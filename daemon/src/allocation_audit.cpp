#include "allocation_audit.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// Under clang's ThreadSanitizer the runtime defines the global operator new/delete itself (linked whole into
// the executable, so a second definition is a link error): there the audit counts through the sanitizer's
// allocation hook instead, which sees every heap allocation of the process (new and malloc alike). gcc's
// runtime is a shared library, whose operator new this file's replaces as usual.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define R2R_AUDIT_WITH_SANITIZER_HOOK 1
#endif
#endif
#ifdef R2R_AUDIT_WITH_SANITIZER_HOOK
#include <sanitizer/allocator_interface.h>
#endif

namespace r2r::daemon {

namespace {
thread_local bool t_audited = false;
std::atomic<std::int64_t> g_allocations{0};

#ifndef R2R_AUDIT_WITH_SANITIZER_HOOK
void* allocate(std::size_t n, std::size_t align, bool nothrow) {
  if (t_audited) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (n == 0) n = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(n);
  } else if (::posix_memalign(&p, align, n) != 0) {
    p = nullptr;
  }
  if (p == nullptr && !nothrow) throw std::bad_alloc();
  return p;
}
#else
void count_allocation(const volatile void*, std::size_t) {
  if (t_audited) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
void ignore_free(const volatile void*) {}
[[maybe_unused]] const int g_hook_installed = __sanitizer_install_malloc_and_free_hooks(count_allocation, ignore_free);
#endif
}  // namespace

void audit_allocations_on_this_thread(bool on) { t_audited = on; }
std::int64_t audited_allocations() { return g_allocations.load(std::memory_order_relaxed); }
void reset_audited_allocations() { g_allocations.store(0, std::memory_order_relaxed); }

}  // namespace r2r::daemon

#ifndef R2R_AUDIT_WITH_SANITIZER_HOOK
using r2r::daemon::allocate;

void* operator new(std::size_t n) { return allocate(n, 0, false); }
void* operator new[](std::size_t n) { return allocate(n, 0, false); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, 0, true); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, 0, true); }
void* operator new(std::size_t n, std::align_val_t a) { return allocate(n, static_cast<std::size_t>(a), false); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate(n, static_cast<std::size_t>(a), false); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate(n, static_cast<std::size_t>(a), true);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate(n, static_cast<std::size_t>(a), true);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
#endif
