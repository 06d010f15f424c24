// SPDX-License-Identifier: MIT
// Per-bus adapter personality: functionality mask, clock, and the one status -> errno mapping.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "protocol/i2c_message.hpp"

namespace hil::protocol {

/// I2C_FUNC_* bits (linux/i2c.h, docs/references/devices.md §4.4).
namespace funcs {
inline constexpr std::uint64_t kI2c = 0x00000001;
inline constexpr std::uint64_t kTenBitAddr = 0x00000002;
inline constexpr std::uint64_t kProtocolMangling = 0x00000004;
inline constexpr std::uint64_t kSmbusPec = 0x00000008;
inline constexpr std::uint64_t kNoStart = 0x00000010;
inline constexpr std::uint64_t kSmbusBlockProcCall = 0x00008000;
inline constexpr std::uint64_t kSmbusQuick = 0x00010000;
inline constexpr std::uint64_t kSmbusReadByte = 0x00020000;
inline constexpr std::uint64_t kSmbusWriteByte = 0x00040000;
inline constexpr std::uint64_t kSmbusReadByteData = 0x00080000;
inline constexpr std::uint64_t kSmbusWriteByteData = 0x00100000;
inline constexpr std::uint64_t kSmbusReadWordData = 0x00200000;
inline constexpr std::uint64_t kSmbusWriteWordData = 0x00400000;
inline constexpr std::uint64_t kSmbusProcCall = 0x00800000;
inline constexpr std::uint64_t kSmbusReadBlockData = 0x01000000;
inline constexpr std::uint64_t kSmbusWriteBlockData = 0x02000000;
inline constexpr std::uint64_t kSmbusReadI2cBlock = 0x04000000;
inline constexpr std::uint64_t kSmbusWriteI2cBlock = 0x08000000;
/// What the i2c core can emulate on a plain I2C adapter (I2C_FUNC_SMBUS_EMUL).
inline constexpr std::uint64_t kSmbusEmul =
    kSmbusQuick | kSmbusReadByte | kSmbusWriteByte | kSmbusReadByteData | kSmbusWriteByteData |
    kSmbusReadWordData | kSmbusWriteWordData | kSmbusProcCall | kSmbusWriteBlockData |
    kSmbusReadI2cBlock | kSmbusWriteI2cBlock | kSmbusPec;
}  // namespace funcs

/// Which real adapter a bus behaves like (docs/references/devices.md §4.8, §5 #22).
enum class AdapterKind : std::uint8_t {
  /// Follows Documentation/i2c/fault-codes.rst: address NACK -> ENXIO, data NACK -> EIO.
  kGeneric = 0,
  /// Raspberry Pi i2c-bcm2835: EREMOTEIO for NACKs, EOPNOTSUPP when a read is not the last
  /// message of a combined transfer, no I2C_M_RECV_LEN, 100 kHz default clock.
  kBcm2835 = 1,
};
inline constexpr std::uint8_t kLastAdapterKind = 1;

/// The behaviour of one emulated adapter.
struct AdapterProfile {
  AdapterKind kind = AdapterKind::kBcm2835;
  std::uint32_t clock_hz = 100'000;  ///< SCL frequency used for modelled bus time.

  /// Parses "generic" or "bcm2835"; std::nullopt for anything else.
  static std::optional<AdapterKind> parse_kind(std::string_view name);
  static std::string_view kind_name(AdapterKind kind);

  /// The I2C_FUNCS mask this adapter reports (bcm2835: I2C | SMBUS_EMUL = 0x0EFF0009).
  [[nodiscard]] std::uint64_t functionality() const;
  /// The errno (positive) a transfer that ended with `status` returns to userspace; 0 for kOk.
  [[nodiscard]] int to_errno(I2cStatus status) const;
  /// What the adapter driver refuses before touching the bus (kOk when acceptable):
  /// 10-bit addresses, protocol mangling, and per-kind limits (bcm2835: a read that is not the
  /// last message; I2C_M_RECV_LEN).
  [[nodiscard]] I2cStatus check(std::span<const I2cMessage> messages) const;
};

}  // namespace hil::protocol
