// The QEMU image has no heap (8 KB RAM): every allocation entry point is
// defined here to need a symbol nothing defines, so any use of new, delete,
// malloc and friends fails the link and names the reason. Unused, these
// definitions are dropped by --gc-sections and cost nothing.
#include <cstddef>
#include <new>

extern "C" void ropegrip_qemu_image_has_no_heap__new_delete_or_malloc_was_used();

namespace {
[[noreturn]] void no_heap() {
  ropegrip_qemu_image_has_no_heap__new_delete_or_malloc_was_used();
  __builtin_unreachable();
}
}  // namespace

extern "C" {
void* malloc(std::size_t) {
  no_heap();
}
void* calloc(std::size_t, std::size_t) {
  no_heap();
}
void* realloc(void*, std::size_t) {
  no_heap();
}
void free(void*) {
  no_heap();
}
void* _sbrk(int) {
  no_heap();
}
void* _malloc_r(void*, std::size_t) {
  no_heap();
}
void _free_r(void*, void*) {
  no_heap();
}
}

void* operator new(std::size_t) {
  no_heap();
}
void* operator new[](std::size_t) {
  no_heap();
}
void* operator new(std::size_t, const std::nothrow_t&) noexcept {
  no_heap();
}
void* operator new[](std::size_t, const std::nothrow_t&) noexcept {
  no_heap();
}
void operator delete(void*) noexcept {
  no_heap();
}
void operator delete[](void*) noexcept {
  no_heap();
}
void operator delete(void*, std::size_t) noexcept {
  no_heap();
}
void operator delete[](void*, std::size_t) noexcept {
  no_heap();
}
