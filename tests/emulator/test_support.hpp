// SPDX-License-Identifier: MIT
// Helpers for device tests: drive devices over an I2cBus the way a host driver would.
#pragma once

#include <string>
#include <vector>

#include "emulator/event_sink.hpp"
#include "emulator/i2c_bus.hpp"
#include "protocol/emulator_wire.hpp"
#include "protocol/i2c_message.hpp"

namespace hil::test {

using protocol::I2cMessage;
using protocol::I2cStatus;

/// Records events for assertions.
class RecordingSink final : public emulator::EventSink {
 public:
  struct Entry {
    std::string source, kind, detail;
  };
  void emit(std::string_view source, std::string_view kind, std::string detail) override {
    entries.push_back({std::string(source), std::string(kind), std::move(detail)});
  }
  [[nodiscard]] int count(const std::string& kind) const {
    int n = 0;
    for (const auto& e : entries) n += e.kind == kind ? 1 : 0;
    return n;
  }
  std::vector<Entry> entries;
};

/// A scenario's [plant] table for the integrator ẋ = b·u, y = x (states x, input u, output y).
inline std::string integrator_plant(const std::string& b = "1") {
  return "[plant]\ntype = \"linear_state_space\"\n[plant.params]\nstates = [\"x\"]\n"
         "inputs = [\"u\"]\noutputs = [\"y\"]\nA = [[0]]\nB = [[" +
         b + "]]\nC = [[1]]\nD = [[0]]\n";
}

/// A DAQ request to board Dev1 (the DAQ service tests).
inline protocol::wire::DaqRequest daq_request(
    protocol::wire::DaqOp op, std::vector<protocol::wire::DaqChannelSpec> channels) {
  protocol::wire::DaqRequest q;
  q.op = op;
  q.board = "Dev1";
  q.channels = std::move(channels);
  return q;
}

/// Register read: write pointer, repeated START, read n bytes.
inline std::vector<std::uint8_t> read_regs(emulator::I2cBus& bus, std::uint8_t addr,
                                           std::uint8_t reg, std::size_t n,
                                           I2cStatus* status = nullptr) {
  std::vector<I2cMessage> t{{addr, 0, {reg}},
                            {addr, protocol::msg_flags::kRead, std::vector<std::uint8_t>(n)}};
  const auto r = bus.transfer(t);
  if (status != nullptr) *status = r.status;
  return r.status == I2cStatus::kOk ? t[1].data : std::vector<std::uint8_t>{};
}

inline std::uint8_t read_reg(emulator::I2cBus& bus, std::uint8_t addr, std::uint8_t reg) {
  const auto v = read_regs(bus, addr, reg, 1);
  return v.empty() ? 0xEE : v[0];
}

inline I2cStatus write_regs(emulator::I2cBus& bus, std::uint8_t addr, std::uint8_t reg,
                            std::vector<std::uint8_t> values) {
  values.insert(values.begin(), reg);
  std::vector<I2cMessage> t{{addr, 0, values}};
  return bus.transfer(t).status;
}

inline std::int16_t be16(const std::vector<std::uint8_t>& v, std::size_t at) {
  return static_cast<std::int16_t>((v.at(at) << 8) | v.at(at + 1));
}

}  // namespace hil::test
