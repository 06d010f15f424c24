// SPDX-License-Identifier: MIT
// I2C vocabulary shared by the bridge and the emulator: messages, flags and transfer status.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

namespace hil::protocol {

/// `struct i2c_msg` flag bits (linux/i2c.h, docs/references/devices.md §4.3).
namespace msg_flags {
inline constexpr std::uint16_t kRead = 0x0001;        ///< I2C_M_RD
inline constexpr std::uint16_t kTenBit = 0x0010;      ///< I2C_M_TEN
inline constexpr std::uint16_t kDmaSafe = 0x0200;     ///< I2C_M_DMA_SAFE (kernel-internal)
inline constexpr std::uint16_t kRecvLen = 0x0400;     ///< I2C_M_RECV_LEN
inline constexpr std::uint16_t kNoReadAck = 0x0800;   ///< I2C_M_NO_RD_ACK
inline constexpr std::uint16_t kIgnoreNak = 0x1000;   ///< I2C_M_IGNORE_NAK
inline constexpr std::uint16_t kRevDirAddr = 0x2000;  ///< I2C_M_REV_DIR_ADDR
inline constexpr std::uint16_t kNoStart = 0x4000;     ///< I2C_M_NOSTART
inline constexpr std::uint16_t kStop = 0x8000;        ///< I2C_M_STOP
/// Flags that change what goes on the wire ("protocol mangling").
inline constexpr std::uint16_t kMangling = kNoReadAck | kIgnoreNak | kRevDirAddr | kNoStart;
}  // namespace msg_flags

/// SMBus block limit (I2C_SMBUS_BLOCK_MAX).
inline constexpr std::size_t kSmbusBlockMax = 32;
/// Largest message i2c-dev accepts in I2C_RDWR, and the clip applied to read()/write().
inline constexpr std::size_t kMaxMessageLength = 8192;
/// Most messages one I2C_RDWR may carry (I2C_RDWR_IOCTL_MAX_MSGS).
inline constexpr std::size_t kMaxMessages = 42;

/// One segment of an I2C transaction, as carried by I2C_RDWR.
struct I2cMessage {
  std::uint16_t address = 0;  ///< 7-bit target address (10-bit only with kTenBit).
  std::uint16_t flags = 0;    ///< msg_flags bits.
  /// Bytes written; for a read, sized to the requested length and filled in by the transfer.
  /// A kRecvLen read comes back as [count, data...].
  std::vector<std::uint8_t> data;

  [[nodiscard]] bool is_read() const { return (flags & msg_flags::kRead) != 0; }
  friend bool operator==(const I2cMessage&, const I2cMessage&) = default;
};

/// How a transfer ended. Each value maps to exactly one errno per adapter profile.
enum class I2cStatus : std::uint8_t {
  kOk = 0,
  kAddressNack = 1,      ///< Nobody acknowledged the address byte.
  kDataNack = 2,         ///< The target refused a data byte.
  kTimeout = 3,          ///< The adapter gave up (injected, or the emulator stopped answering).
  kUnsupported = 4,      ///< The adapter cannot do what was asked (10-bit, mangling, ...).
  kBadLength = 5,        ///< SMBus block count byte out of 1..32.
  kPecError = 6,         ///< SMBus packet error check mismatch.
  kArbitrationLost = 7,  ///< Another master won the bus.
  kBusError = 8,         ///< Anything else that breaks a transfer.
};
inline constexpr std::uint8_t kLastI2cStatus = 8;

/// Readable name of a status ("address NACK"), for logs and events.
std::string_view to_string(I2cStatus status);

}  // namespace hil::protocol
