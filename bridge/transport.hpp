// SPDX-License-Identifier: MIT
// The seam between bridge front ends and an emulator: request frame in, reply frame out.
#pragma once

#include <chrono>
#include <string>

#include "protocol/emulator_wire.hpp"

namespace hil::bridge {

/// The only path from bridge code to the emulator.
class Transport {
 public:
  Transport() = default;
  virtual ~Transport() = default;
  Transport(const Transport&) = delete;
  Transport& operator=(const Transport&) = delete;

  /// Sends `request` and waits up to `timeout` for the matching reply. Returns 0, or a positive
  /// errno (EIO when the emulator went away or answered garbage, ETIMEDOUT when it did not
  /// answer in time); `error` then says what happened in one line. The request's contents may
  /// be consumed (an in-process engine serves I2C messages in place); a caller that needs them
  /// back takes them from `request` afterwards.
  virtual int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
                   std::chrono::milliseconds timeout, std::string& error) = 0;
};

}  // namespace hil::bridge
