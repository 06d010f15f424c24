// SPDX-License-Identifier: MIT
// /dev/comediN served from an emulated PCI-6221 (docs/comedi.md): the ioctls, read() and mmap()
// of the kernel's comedi core (comedi_fops.c) with the subdevices of its ni_pcimio driver
// (ni_pcimio.hpp), turned into DAQ requests to the engine, the same ones the drop-in NI-DAQmx
// library makes. A Device is one board as this process sees it (shared by its open files, as
// the kernel's comedi_device is); a File is one open file description.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "bridge/preload/user_memory.hpp"
#include "bridge/runtime.hpp"

namespace hil::bridge::comedi {

class Device;

/// A file's read and write subdevices (COMEDI_SETRSUBD, COMEDI_SETWSUBD; the board's AI and AO
/// unless set).
struct Subdevs {
  int read = 0, write = 1;
};

/// The device of /dev/comedi`minor`, which is the engine's board `board` ("Dev1"), made on first
/// use and kept for the process's life.
std::shared_ptr<Device> device(Runtime& runtime, const std::string& board, int minor);
/// A device of its own, not kept (the fuzzer's: a fresh board state for each input).
std::shared_ptr<Device> make_device(Runtime& runtime, const std::string& board, int minor);

/// The program unmapped [addr, addr + length) (munmap, mremap): a buffer's mapping there is
/// gone, so the buffer may change its size again.
void unmapped(const void* addr, std::size_t length);

class File {
 public:
  explicit File(std::shared_ptr<Device> device);
  /// The kernel's release: this file's command is cancelled and its locks dropped.
  ~File();
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  /// ioctl(2): >= 0 on success, -errno on failure. `arg` and every pointer it holds point into
  /// `memory`.
  long ioctl(unsigned long request, unsigned long arg, user::Memory& memory = user::own());
  /// read(2) of the read subdevice's command data; blocks until some is there (unless
  /// `nonblock`); 0 at the end of a command, or when none runs.
  long read(void* buf, std::size_t count, bool nonblock, user::Memory& memory = user::own());
  /// write(2): no command writes to the board in this emulation (-EOPNOTSUPP, said once).
  long write(std::size_t count);
  /// mmap(2) of the read subdevice's buffer (a memory file the data a command acquires is put
  /// in as it is read from the board): the address, or -errno.
  long mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset);
  /// The minor number (N of /dev/comediN).
  [[nodiscard]] int minor() const;

 private:
  std::shared_ptr<Device> device_;
  Subdevs subdevs_;
};

}  // namespace hil::bridge::comedi
