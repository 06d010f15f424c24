// SPDX-License-Identifier: MIT
// The controller's memory, read and written the way the kernel's copy_from_user/copy_to_user do
// it for an ioctl: a pointer the program could not use itself is EFAULT, never a fault in the
// bridge. A page is checked once with the kernel (process_vm_readv/writev on our own process, or
// a pipe where those are not allowed) and remembered; munmap, mprotect and mremap (interposed)
// forget what they change. Cheap after the first call on a buffer: no system call.
#pragma once

#include <cstddef>
#include <string>

namespace hil::bridge::user {

/// Copies `n` bytes from the program's `src` into `dst`; false (nothing copied) if any byte of
/// `src` is not readable.
bool read(void* dst, const void* src, std::size_t n);
/// Copies `n` bytes from `src` into the program's `dst`; false (nothing copied) if any byte of
/// `dst` is not writable.
bool write(void* dst, const void* src, std::size_t n);
/// True if every byte of [p, p + n) is readable (writable: `for_write`).
bool usable(const void* p, std::size_t n, bool for_write);
/// A mapping of [p, p + n) changed: checks made there no longer hold.
void forget(const void* p, std::size_t n);
/// Whose memory an I2C session's ioctl, read and write arguments point into: this process's (the
/// preload, through the functions above) or another process's (the seccomp bridge: the target's,
/// through process_vm_readv/writev). Same contract as read/write above.
class Memory {
 public:
  Memory() = default;
  Memory(const Memory&) = delete;
  Memory& operator=(const Memory&) = delete;
  virtual ~Memory() = default;
  virtual bool read(void* dst, const void* src, std::size_t n) = 0;
  virtual bool write(void* dst, const void* src, std::size_t n) = 0;
};
/// This process's memory (read and write above).
Memory& own();

/// The program's NUL-terminated string at `p` (at most `max` bytes are looked at); false if it is
/// not readable up to its NUL (or longer than `max`).
bool string(const char* p, std::string& out, std::size_t max = 4096);

}  // namespace hil::bridge::user
