// SPDX-License-Identifier: MIT
#include "emulator/i2c_bus.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace hil::emulator {

using protocol::I2cStatus;
namespace mf = protocol::msg_flags;

void I2cBus::attach(std::uint8_t address, I2cTarget& target) {
  if (address < 0x08 || address > 0x77) {
    throw std::invalid_argument(fmt::format("I2C address 0x{:02x} is reserved", address));
  }
  if (targets_[address] != nullptr) {
    throw std::invalid_argument(fmt::format("I2C address 0x{:02x} is already taken", address));
  }
  targets_[address] = &target;
}

void I2cBus::detach(std::uint8_t address) {
  if (address < targets_.size()) targets_[address] = nullptr;
}

bool I2cBus::move(std::uint8_t from, std::uint8_t to) {
  if (from >= targets_.size() || to >= targets_.size()) return false;
  if (from == to) return true;
  if (targets_[to] != nullptr || targets_[from] == nullptr) return false;
  targets_[to] = targets_[from];
  targets_[from] = nullptr;
  return true;
}

I2cTarget* I2cBus::target_at(std::uint8_t address) const {
  return address < targets_.size() ? targets_[address] : nullptr;
}

std::uint64_t I2cBus::bit_time_ns(std::uint32_t bits) const {
  return std::uint64_t{bits} * 1'000'000'000ull / std::max<std::uint32_t>(profile_.clock_hz, 1);
}

TransferResult I2cBus::transfer(std::span<protocol::I2cMessage> messages,
                                const BusInjection* injection) {
  TransferResult result;
  result.status = profile_.check(messages);
  if (result.status != I2cStatus::kOk) result.on_wire = false;
  if (result.status != I2cStatus::kOk || messages.empty()) return result;

  std::array<I2cTarget*, protocol::kMaxMessages> touched{};
  std::size_t touched_count = 0;
  auto remember = [&](I2cTarget* t) {
    if (std::find(touched.begin(), touched.begin() + touched_count, t) ==
        touched.begin() + touched_count) {
      touched[touched_count++] = t;
    }
  };

  for (protocol::I2cMessage& m : messages) {
    result.failed_message = static_cast<std::size_t>(&m - messages.data());
    result.failed_bytes = 0;
    result.bits += 1 + 9;  // (repeated) START, then address byte + ACK
    const bool injected = injection != nullptr && injection->message == result.failed_message;
    if (injected && injection->status != I2cStatus::kDataNack) {
      result.status = injection->status;  // at the address byte: no target sees the message
      break;
    }
    I2cTarget* const target = m.address < targets_.size() ? targets_[m.address] : nullptr;
    const Direction dir = m.is_read() ? Direction::kRead : Direction::kWrite;
    if (target == nullptr) {
      result.status = I2cStatus::kAddressNack;
      break;
    }
    remember(target);
    if (target->on_start(dir) == Ack::kNack) {
      result.status = I2cStatus::kAddressNack;
      break;
    }
    if (m.is_read()) {
      if ((m.flags & mf::kRecvLen) != 0) {
        // SMBus block read: the first byte says how many follow (1..32). Bytes the caller
        // asked for beyond the count byte (a PEC byte) are read after the block.
        const std::size_t extra = m.data.empty() ? 0 : m.data.size() - 1;
        const std::uint8_t count = target->on_read();
        result.bits += 9;
        m.data.assign(1, count);
        if (count == 0 || count > protocol::kSmbusBlockMax) {
          result.status = I2cStatus::kBadLength;
          result.failed_bytes = 1;
          break;
        }
        for (std::size_t i = 0; i < count + extra; ++i) {
          m.data.push_back(target->on_read());
          result.bits += 9;
        }
      } else {
        for (std::uint8_t& b : m.data) {
          b = target->on_read();
          result.bits += 9;
        }
      }
    } else {
      bool nacked = false;
      for (const std::uint8_t b : m.data) {
        result.bits += 9;
        ++result.failed_bytes;
        if (injected && result.failed_bytes == injection->byte) {
          nacked = true;  // refused by the fault: the target never takes the byte
          break;
        }
        if (target->on_write(b) == Ack::kNack) {
          nacked = true;
          break;
        }
      }
      if (nacked) {
        result.status = I2cStatus::kDataNack;
        break;
      }
    }
  }
  result.bits += 1;  // STOP
  for (std::size_t i = 0; i < touched_count; ++i) touched[i]->on_stop();
  return result;
}

}  // namespace hil::emulator
