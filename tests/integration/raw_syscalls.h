// SPDX-License-Identifier: MIT
// Force-included (-include) into a reference controller to make a raw-syscall build of it: its
// open, ioctl, read and write of the device become syscall(2) calls, as in Go programs, Rust
// crates without libc, or hand-written syscall code. LD_PRELOAD does not see them; the seccomp
// bridge does (hil run --bridge seccomp).
#pragma once
#include <fcntl.h>
#include <stdarg.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <unistd.h>

static inline int raw_open(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const int mode = (flags & O_CREAT) != 0 ? va_arg(ap, int) : 0;
  va_end(ap);
  return (int)syscall(SYS_openat, AT_FDCWD, path, flags, mode);
}
#define open(...) raw_open(__VA_ARGS__)
#define ioctl(fd, request, arg) ((int)syscall(SYS_ioctl, (fd), (request), (arg)))
#define read(fd, buf, n) ((ssize_t)syscall(SYS_read, (fd), (buf), (n)))
#define write(fd, buf, n) ((ssize_t)syscall(SYS_write, (fd), (buf), (n)))
