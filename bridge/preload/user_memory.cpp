// SPDX-License-Identifier: MIT
#include "bridge/preload/user_memory.hpp"

#include <fcntl.h>
#include <sys/syscall.h>
#include <sys/uio.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>

namespace hil::bridge::user {
namespace {

constexpr std::uintptr_t kPage = 4096;
/// The lowest user page and the end of the user half of the address space (x86-64 and AArch64
/// with 48-bit virtual addresses): anything outside is EFAULT without asking the kernel.
constexpr std::uintptr_t kLowest = 0x10000;
constexpr std::uintptr_t kUserEnd = std::uintptr_t{1} << 47;

/// Pages known good: a small direct-mapped cache of page numbers with what was checked.
/// Entries are whole 64-bit words (page << 2 | readable | writable << 1), read and written
/// atomically, so threads share it without a lock; a lost race only costs one more check.
constexpr std::size_t kSlots = 512;
std::array<std::atomic<std::uint64_t>, kSlots> g_pages{};

std::atomic<std::uint64_t>& slot(std::uintptr_t page) {
  return g_pages[(page ^ (page >> 9)) % kSlots];
}

bool cached(std::uintptr_t page, bool for_write) {
  const std::uint64_t e = slot(page).load(std::memory_order_relaxed);
  return (e >> 2) == page && (e & (for_write ? 2u : 1u)) != 0;
}

void remember(std::uintptr_t page, bool writable) {
  slot(page).store((std::uint64_t{page} << 2) | 1u | (writable ? 2u : 0u),
                   std::memory_order_relaxed);
}

/// Asks the kernel whether one byte at `p` can be read (and written back unchanged).
bool probe(const void* p, bool for_write) {
  static std::atomic<int> use_pipe{0};  // 1: process_vm_* are not allowed here
  char byte = 0;
  if (use_pipe.load(std::memory_order_relaxed) == 0) {
    iovec local{&byte, 1}, remote{const_cast<void*>(p), 1};
    const pid_t me = ::getpid();
    // The counts and flags are unsigned long in the kernel, and the flags are syscall()'s
    // seventh argument, on the stack: an int there leaves the slot's upper half undefined (an
    // ASan build saw EINVAL from stack garbage), so every one is passed as unsigned long.
    constexpr unsigned long kOne = 1, kNoFlags = 0;
    const long r = ::syscall(SYS_process_vm_readv, me, &local, kOne, &remote, kOne, kNoFlags);
    if (r == 1) {
      if (!for_write) return true;
      const long w = ::syscall(SYS_process_vm_writev, me, &local, kOne, &remote, kOne, kNoFlags);
      if (w == 1) return true;
      if (errno == EFAULT) return false;
    } else if (errno == EFAULT) {
      return false;
    }
    // Not allowed here (a seccomp filter, a container): the pipe from now on. Any other error
    // says nothing about the pointer: the pipe answers for this one.
    if (errno == ENOSYS || errno == EPERM) use_pipe.store(1, std::memory_order_relaxed);
  }
  // A pipe: writing from `p` needs it readable; reading the same byte back into it, writable.
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC | O_NONBLOCK) != 0) return false;
  bool ok = ::syscall(SYS_write, fds[1], p, 1) == 1;
  if (ok && for_write) ok = ::syscall(SYS_read, fds[0], const_cast<void*>(p), 1) == 1;
  ::close(fds[0]);
  ::close(fds[1]);
  return ok;
}

}  // namespace

bool usable(const void* p, std::size_t n, bool for_write) {
  if (n == 0) return true;
  const auto start = reinterpret_cast<std::uintptr_t>(p);
  if (start < kLowest || start >= kUserEnd || n > kUserEnd - start) return false;
  const std::uintptr_t last = (start + n - 1) / kPage;
  for (std::uintptr_t page = start / kPage; page <= last; ++page) {
    if (cached(page, for_write)) continue;
    const void* at = reinterpret_cast<const void*>(std::max(start, page * kPage));
    if (!probe(at, for_write)) return false;
    // A page readable but probed only for reading is remembered as readable only.
    remember(page, for_write);
  }
  return true;
}

bool read(void* dst, const void* src, std::size_t n) {
  if (!usable(src, n, false)) return false;
  std::memcpy(dst, src, n);
  return true;
}

bool write(void* dst, const void* src, std::size_t n) {
  if (!usable(dst, n, true)) return false;
  std::memcpy(dst, src, n);
  return true;
}

bool string(const char* p, std::string& out, std::size_t max) {
  out.clear();
  auto at = reinterpret_cast<std::uintptr_t>(p);
  while (out.size() <= max) {
    // One page at a time: a string may end just before an unmapped page.
    const std::size_t in_page = kPage - (at % kPage);
    if (!usable(reinterpret_cast<const void*>(at), 1, false)) return false;
    const char* chunk = reinterpret_cast<const char*>(at);
    const void* nul = std::memchr(chunk, '\0', in_page);
    if (nul != nullptr) {
      out.append(chunk, static_cast<const char*>(nul) - chunk);
      return out.size() <= max;
    }
    out.append(chunk, in_page);
    at += in_page;
  }
  return false;
}

void forget(const void* p, std::size_t n) {
  const auto start = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = start / kPage,
                       last = (start + std::max<std::size_t>(n, 1) - 1) / kPage;
  if (last - first >= kSlots) {
    for (auto& s : g_pages) s.store(0, std::memory_order_relaxed);
    return;
  }
  for (std::uintptr_t page = first; page <= last; ++page) {
    auto& s = slot(page);
    if ((s.load(std::memory_order_relaxed) >> 2) == page) s.store(0, std::memory_order_relaxed);
  }
}

Memory& own() {
  class Own final : public Memory {
   public:
    bool read(void* dst, const void* src, std::size_t n) override {
      return user::read(dst, src, n);
    }
    bool write(void* dst, const void* src, std::size_t n) override {
      return user::write(dst, src, n);
    }
  };
  static Own memory;
  return memory;
}

}  // namespace hil::bridge::user
