// Build check (not part of the image): an application that allocates.
// Linked like the QEMU image, it must fail on no_heap.cpp's missing symbol.
#include <cstdint>

#include "../startup.hpp"

namespace {
volatile std::uintptr_t g_sink;
}

int ropegrip::firmware::qemu::startup::application() {
  int* p = new int(42);
  g_sink = reinterpret_cast<std::uintptr_t>(p);
  return 0;
}
