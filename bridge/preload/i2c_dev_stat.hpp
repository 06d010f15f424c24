// SPDX-License-Identifier: MIT
// What stat(2) says about /dev/i2c-N, for both bridges (the preload and the seccomp supervisor):
// a character device 89:N, mode crw------- root:root (as udev leaves it without a rule), on
// devtmpfs.
#pragma once

#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <cstring>

namespace hil::bridge {

inline constexpr unsigned kI2cMajor = 89;
/// The preload's device numbers: a bus N is N; /dev/comediN is kComediBase + N (major 98).
inline constexpr int kComediBase = 1 << 16;
inline constexpr unsigned kComediMajor = 98;

template <typename Stat>
void fill_i2c_stat(Stat* st, int bus) {
  std::memset(st, 0, sizeof(*st));
  st->st_dev = makedev(0, 5);
  st->st_ino = 1000 + static_cast<unsigned>(bus);
  st->st_mode = S_IFCHR | 0600;
  st->st_nlink = 1;
  st->st_rdev = bus >= kComediBase ? makedev(kComediMajor, static_cast<unsigned>(bus - kComediBase))
                                   : makedev(kI2cMajor, static_cast<unsigned>(bus));
  st->st_blksize = 4096;
}

inline void fill_i2c_statx(struct statx* st, int bus) {
  std::memset(st, 0, sizeof(*st));
  st->stx_mask = STATX_BASIC_STATS;
  st->stx_blksize = 4096;
  st->stx_nlink = 1;
  st->stx_mode = S_IFCHR | 0600;
  st->stx_ino = 1000 + static_cast<unsigned>(bus);
  st->stx_rdev_major = bus >= kComediBase ? kComediMajor : kI2cMajor;
  st->stx_rdev_minor = static_cast<unsigned>(bus >= kComediBase ? bus - kComediBase : bus);
  st->stx_dev_major = 0;
  st->stx_dev_minor = 5;
}

}  // namespace hil::bridge
