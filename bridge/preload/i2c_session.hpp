// SPDX-License-Identifier: MIT
// One open /dev/i2c-N file: the i2c-dev per-fd state (target address, 10-bit, PEC, retries,
// timeout) and the ioctl/read/write semantics of drivers/i2c/i2c-dev.c over a Transport.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>

#include <string>
#include "bridge/preload/real_sync.hpp"

#include "bridge/preload/user_memory.hpp"
#include "bridge/transport.hpp"
#include "protocol/adapter_profile.hpp"
#include "protocol/i2c_message.hpp"

namespace hil::bridge {

/// Serialises calls on the shared connection and turns replies into errno values.
class Link {
 public:
  explicit Link(Transport& transport) : transport_(transport) {}
  /// Runs one I2C transaction on `bus`. Read messages are filled in on success.
  /// Returns 0 or a positive errno (mapped through `profile`; EIO if the emulator is gone).
  int transfer(std::uint8_t bus, const protocol::AdapterProfile& profile,
               std::vector<protocol::I2cMessage>& messages, std::chrono::milliseconds timeout,
               protocol::I2cStatus* status_out = nullptr);

 private:
  Transport& transport_;
  real::Mutex mutex_;  // libc's: the bridge's own locks are not the controller's to schedule
  std::string last_error_;
  bool reported_ = false;
};

class I2cSession {
 public:
  I2cSession(Link& link, std::uint8_t bus, protocol::AdapterProfile profile)
      : link_(link), bus_(bus), profile_(profile) {}

  /// ioctl(2) on the fd: >= 0 on success, -errno on failure. `arg` is the raw third argument;
  /// it and every pointer it holds point into `memory`.
  long ioctl(unsigned long request, unsigned long arg, user::Memory& memory = user::own());
  /// read(2)/write(2): plain master receive/send at the I2C_SLAVE address.
  long read(void* buf, std::size_t count, user::Memory& memory = user::own());
  long write(const void* buf, std::size_t count, user::Memory& memory = user::own());
  /// The bus this file is of.
  [[nodiscard]] std::uint8_t bus() const { return bus_; }

 private:
  long rdwr(unsigned long arg, user::Memory& memory);
  long smbus(unsigned long arg, user::Memory& memory);
  [[nodiscard]] std::chrono::milliseconds timeout() const;

  Link& link_;
  std::uint8_t bus_;
  protocol::AdapterProfile profile_;
  real::Mutex mutex_;
  std::uint16_t address_ = 0;
  bool tenbit_ = false;
  bool pec_ = false;
  unsigned long retries_ = 0;
  unsigned long timeout_10ms_ = 100;  ///< i2c core default: HZ, i.e. 1 s.
};

}  // namespace hil::bridge
