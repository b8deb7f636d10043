// Build check (not part of the image): a translation unit that allocates.
// Linked like the image, it must fail on the heap guard (heap_guard.cpp).
#include <cstdint>

namespace {
volatile std::uintptr_t g_sink;
}

int main() {
  int* p = new int(42);
  g_sink = reinterpret_cast<std::uintptr_t>(p);
  for (;;) {
  }
}
