// SPDX-License-Identifier: MIT
// SMBus transactions expressed as I2C transfers, the way the Linux i2c core emulates them
// (i2c_smbus_xfer_emulated; docs/references/devices.md §4.5), including SMBus PEC.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "protocol/i2c_message.hpp"

namespace hil::protocol {

/// SMBus transaction sizes (I2C_SMBUS_* in linux/i2c.h).
enum class SmbusSize : std::uint32_t {
  kQuick = 0,
  kByte = 1,
  kByteData = 2,
  kWordData = 3,
  kProcCall = 4,
  kBlockData = 5,
  kI2cBlockBroken = 6,
  kBlockProcCall = 7,
  kI2cBlockData = 8,
};

inline constexpr std::uint8_t kSmbusRead = 1;   ///< I2C_SMBUS_READ
inline constexpr std::uint8_t kSmbusWrite = 0;  ///< I2C_SMBUS_WRITE

/// `union i2c_smbus_data` as raw bytes: byte = [0], word = [0] | [1] << 8 (x86 is little-endian),
/// block = [0] count then up to 32 bytes, plus two spare bytes.
using SmbusData = std::array<std::uint8_t, kSmbusBlockMax + 2>;

/// One I2C_SMBUS request, after i2c-dev's own argument checks.
struct SmbusRequest {
  std::uint16_t address = 0;
  std::uint16_t address_flags = 0;  ///< msg_flags::kTenBit when I2C_TENBIT is on.
  std::uint8_t read_write = kSmbusWrite;
  std::uint8_t command = 0;
  SmbusSize size = SmbusSize::kQuick;
  bool pec = false;  ///< I2C_PEC enabled on the file descriptor.
};

/// The I2C messages for a request, or the errno (EINVAL, EOPNOTSUPP) the kernel returns before
/// any bus traffic. I2C_BLOCK_BROKEN must already be turned into I2C_BLOCK_DATA by the caller.
struct SmbusPlan {
  std::vector<I2cMessage> messages;
  int error = 0;
};
SmbusPlan smbus_plan(const SmbusRequest& request, const SmbusData& data);

/// Decodes a completed transfer back into `data` (for reads and process calls) and checks PEC.
/// Returns kPecError or kBadLength on failure, kOk otherwise.
I2cStatus smbus_finish(const SmbusRequest& request, std::span<const I2cMessage> messages,
                       SmbusData& data);

/// SMBus PEC: CRC-8, polynomial x^8 + x^2 + x + 1, initial value `crc`.
std::uint8_t smbus_crc8(std::uint8_t crc, std::span<const std::uint8_t> bytes);
/// The 8-bit address byte of a message on the wire: (addr << 1) | R/W.
std::uint8_t address_byte(const I2cMessage& message);

}  // namespace hil::protocol
