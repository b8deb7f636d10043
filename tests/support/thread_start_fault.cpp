#include "thread_start_fault.hpp"

#include <dlfcn.h>
#include <pthread.h>

#include <atomic>
#include <cerrno>

namespace {
std::atomic<int> g_allowed{-1};  // starts left before failing; < 0: unlimited
}  // namespace

namespace ropegrip::test {
void fail_thread_starts_after(int successful_starts) {
  g_allowed.store(successful_starts);
}
}  // namespace ropegrip::test

// libstdc++'s std::thread resolves pthread_create to this definition in the
// executable; the real one is the next in the lookup order.
extern "C" int pthread_create(pthread_t* thread, const pthread_attr_t* attr, void* (*start)(void*),
                              void* arg) {
  using Create = int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*);
  static const Create real = reinterpret_cast<Create>(dlsym(RTLD_NEXT, "pthread_create"));
  int left = g_allowed.load();
  while (left >= 0) {
    if (left == 0) return EAGAIN;
    if (g_allowed.compare_exchange_weak(left, left - 1)) break;
  }
  return real(thread, attr, start, arg);
}
