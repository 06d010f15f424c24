// SPDX-License-Identifier: MIT
// An emulated I2C bus: address -> target, transaction sequencing and modelled bit time.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "emulator/i2c_target.hpp"
#include "protocol/adapter_profile.hpp"
#include "protocol/i2c_message.hpp"

namespace hil::emulator {

struct TransferResult {
  protocol::I2cStatus status = protocol::I2cStatus::kOk;
  std::uint32_t bits = 0;  ///< SCL periods the transaction occupied (START/Sr/STOP count 1 each).
  /// false: the adapter refused the transfer before any traffic (kUnsupported).
  bool on_wire = true;
  /// On failure, the message where it stopped and how many of its data bytes were on the wire
  /// (a NACKed byte counts: it was sent); messages after it never went out.
  std::size_t failed_message = 0, failed_bytes = 0;
  /// Extra time the transfer takes beyond its bits (an injected delay), in nanoseconds.
  std::uint64_t delay_ns = 0;
  /// The fault that made the transfer fail, if one did ("" otherwise).
  std::string_view fault;
};

/// A failure the fault injector (emulator/faults.hpp) makes the bus produce at one message of a
/// transfer: kAddressNack, kTimeout or kArbitrationLost at the message's address byte (no target
/// sees the message), or kDataNack at its data byte `byte` (1-based; the bytes before it reach
/// the target, that one does not).
struct BusInjection {
  protocol::I2cStatus status = protocol::I2cStatus::kOk;
  std::size_t message = 0;
  std::size_t byte = 0;
};

/// A bus with 7-bit addresses. Sequencing is the bus's job: repeated START between messages,
/// STOP at the end even on failure. The adapter profile's checks run before any traffic.
class I2cBus final {
 public:
  explicit I2cBus(protocol::AdapterProfile profile = {}) : profile_(profile) {}
  I2cBus(const I2cBus&) = delete;  // targets hold no back-pointer, but the World keeps one bus
  I2cBus& operator=(const I2cBus&) = delete;

  /// Non-owning. Throws std::invalid_argument if the address is reserved (0x00-0x07,
  /// 0x78-0x7F) or taken.
  void attach(std::uint8_t address, I2cTarget& target);
  /// Removes whatever is at `address` (no-op if nothing is).
  void detach(std::uint8_t address);
  /// Moves the target at `from` to `to`; false (and nothing changes) if `to` is taken.
  bool move(std::uint8_t from, std::uint8_t to);
  [[nodiscard]] I2cTarget* target_at(std::uint8_t address) const;

  /// One transaction. Read messages are filled in place; a kRecvLen read is resized to
  /// [count, data...].
  TransferResult transfer(std::span<protocol::I2cMessage> messages,
                          const BusInjection* injection = nullptr);

  [[nodiscard]] const protocol::AdapterProfile& profile() const { return profile_; }
  /// Bit time of `bits` SCL periods at this bus's clock, in nanoseconds.
  [[nodiscard]] std::uint64_t bit_time_ns(std::uint32_t bits) const;

 private:
  protocol::AdapterProfile profile_;
  std::array<I2cTarget*, 128> targets_{};
};

}  // namespace hil::emulator
