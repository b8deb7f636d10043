// No heap on the MCU: every allocation entry point of the C and C++
// libraries is defined here, in one input section, `.heap_forbidden`. These
// definitions win over newlib's and libsupc++'s (an archive member is only
// pulled in for a symbol still undefined). With --gc-sections the section
// is dropped unless something calls one of them; if anything does, it stays
// and the linker script's ASSERT stops the link:
//   "ropegrip: the heap is forbidden on the MCU (malloc/new/free called) ..."
// `-Wl,--print-gc-sections` or the map file names the caller.
// The bodies never run.
#include <cstddef>
#include <new>

#define ROPEGRIP_FORBIDDEN __attribute__((section(".heap_forbidden"), noinline))

extern "C" {
struct _reent;
ROPEGRIP_FORBIDDEN void* malloc(std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* calloc(std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* realloc(void*, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void free(void*) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* memalign(std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* aligned_alloc(std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN int posix_memalign(void**, std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* valloc(std::size_t) {
  __builtin_trap();
}
// newlib's reentrant forms (what its own functions call) and its break.
ROPEGRIP_FORBIDDEN void* _malloc_r(_reent*, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* _calloc_r(_reent*, std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* _realloc_r(_reent*, void*, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void _free_r(_reent*, void*) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* _memalign_r(_reent*, std::size_t, std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* _sbrk(std::ptrdiff_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* _sbrk_r(_reent*, std::ptrdiff_t) {
  __builtin_trap();
}
}

// Every replaceable global allocation and deallocation function (C++17).
ROPEGRIP_FORBIDDEN void* operator new(std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new[](std::size_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new(std::size_t, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new[](std::size_t, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new(std::size_t, std::align_val_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new[](std::size_t, std::align_val_t) {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new(std::size_t, std::align_val_t,
                                      const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void* operator new[](std::size_t, std::align_val_t,
                                        const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*, std::size_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*, std::size_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*, std::align_val_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*, std::align_val_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*, std::size_t, std::align_val_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*, std::size_t, std::align_val_t) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete(void*, std::align_val_t, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
ROPEGRIP_FORBIDDEN void operator delete[](void*, std::align_val_t, const std::nothrow_t&) noexcept {
  __builtin_trap();
}
