#include "semihosting.hpp"

namespace ropegrip::firmware::qemu::semihosting {
namespace {

constexpr std::uint32_t kSysWrite0 = 0x04;
constexpr std::uint32_t kSysExitExtended = 0x20;
constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026;

std::uint32_t call(std::uint32_t op, const void* arg) {
  register std::uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void write0(const char* text) {
  call(kSysWrite0, text);
}

void exit(int code) {
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, static_cast<std::uint32_t>(code)};
  call(kSysExitExtended, block);
  for (;;) {  // not reached under QEMU
    asm volatile("wfi");
  }
}

void Line::put(char c) {
  if (size_ + 2 < sizeof buffer_) buffer_[size_++] = c;  // room for '\n' and NUL
}

Line& Line::operator<<(const char* text) {
  while (*text != '\0') put(*text++);
  return *this;
}

Line& Line::operator<<(std::uint32_t value) {
  char digits[10];
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value != 0);
  while (n > 0) put(digits[--n]);
  return *this;
}

Line& Line::operator<<(std::int32_t value) {
  if (value < 0) {
    put('-');
    return *this << (0u - static_cast<std::uint32_t>(value));
  }
  return *this << static_cast<std::uint32_t>(value);
}

void Line::end() {
  buffer_[size_++] = '\n';
  buffer_[size_] = '\0';
  write0(buffer_);
  size_ = 0;
}

}  // namespace ropegrip::firmware::qemu::semihosting
