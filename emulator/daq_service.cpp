// SPDX-License-Identifier: MIT
#include "emulator/daq_service.hpp"

#include <fmt/format.h>

#include "emulator/devices/pci6221.hpp"

namespace hil::emulator {

namespace wire = protocol::wire;
namespace daq = protocol::daq;

namespace {

constexpr std::uint64_t kMinConversionNs = 4000;
/// The slowest sample clock the board can make: its slowest timebase (100 kHz, a 10 µs tick)
/// divided by the 32-bit counter's largest count, 2^32 ticks = 42 950 s (2.33e-5 S/s).
constexpr std::uint64_t kMaxClockPeriodNs = (std::uint64_t{1} << 32) * 10'000;
constexpr std::uint64_t kMaxBufferScans = 1u << 24;

wire::DaqReply fail(std::int32_t status, std::string message) {
  wire::DaqReply r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

}  // namespace

std::vector<wire::BoardInfo> board_info(const World& world) {
  std::vector<wire::BoardInfo> out;
  for (const Pci6221* b : world.daq_boards())
    out.push_back({b->name(), Pci6221::kProductType, b->serial_number()});
  return out;
}

void release_client(World& world, std::uint64_t client) {
  for (Pci6221* b : world.daq_boards()) b->stop_acquisitions_of(client);
}

wire::DaqReply serve_daq(World& world, const wire::DaqRequest& q, std::uint64_t client) {
  Pci6221* board = world.daq_board(q.board);
  if (board == nullptr)
    return fail(daq_status::kInvalidDeviceId, fmt::format("Device \"{}\" does not exist", q.board));
  std::vector<DaqChannel> channels;
  for (const wire::DaqChannelSpec& c : q.channels) {
    if (!daq::valid(c.kind) || !daq::valid(c.terminal))
      return fail(daq_status::kInvalidAttributeValue,
                  fmt::format("{}: bad channel kind or terminal", q.board));
    DaqChannel ch{c.kind, c.index, c.terminal, c.range};
    if (const std::int32_t st = board->check(ch); st != daq_status::kOk)
      return fail(st, fmt::format("Physical channel {}/{}{} does not exist on this {}", q.board,
                                  daq::prefix(c.kind), c.index, Pci6221::kProductType));
    channels.push_back(ch);
  }
  wire::DaqReply r;
  r.time_ns = static_cast<std::uint64_t>(world.now().count());
  auto need_channels = [&](std::size_t n) { return channels.size() >= n; };
  switch (q.op) {
    case wire::DaqOp::kSample:
      for (const DaqChannel& ch : channels) r.values.push_back(board->sample(ch));
      return r;
    case wire::DaqOp::kWrite:
      for (std::size_t i = 0; i < channels.size(); ++i) {
        const DaqChannel& ch = channels[i];
        if (ch.kind == DaqChannel::Kind::kAo)
          board->write_ao_code(ch.index, static_cast<std::int32_t>(q.channels[i].value));
        else if (ch.kind == DaqChannel::Kind::kDio)
          board->write_dio(static_cast<std::uint8_t>(q.channels[i].value));
        else
          return fail(
              daq_status::kInvalidAttributeValue,
              fmt::format("{}/{}{} is not an output", q.board, daq::prefix(ch.kind), ch.index));
      }
      return r;
    case wire::DaqOp::kSetDio:
      if (!need_channels(1)) return fail(daq_status::kInvalidAttributeValue, "no DIO port given");
      board->set_dio_direction(static_cast<std::uint8_t>(q.channels[0].value));
      return r;
    case wire::DaqOp::kArmCounter: {
      if (!need_channels(1) || channels[0].kind != DaqChannel::Kind::kCounter)
        return fail(daq_status::kInvalidAttributeValue, "arm needs a counter channel");
      const wire::DaqCounterSetup& s = q.counter;
      if (!daq::valid(s.mode) || s.a_pfi >= Pci6221::kPfiLines || s.b_pfi >= Pci6221::kPfiLines ||
          s.z_pfi >= Pci6221::kPfiLines || !daq::valid(s.z_phase) || !daq::valid(s.direction))
        return fail(daq_status::kInvalidAttributeValue,
                    fmt::format("{}/ctr{}: bad counter setup", q.board, channels[0].index));
      CounterConfig c;
      c.mode = s.mode;
      c.a_pfi = s.a_pfi;
      c.b_pfi = s.b_pfi;
      c.z_pfi = s.z_pfi;
      c.z_enable = s.z_enable != 0;
      c.z_phase = s.z_phase;
      c.z_value = s.z_value;
      c.initial = s.initial;
      c.direction = s.direction;
      c.falling_edge = s.falling != 0;
      board->arm_counter(channels[0].index, c);
      return r;
    }
    case wire::DaqOp::kDisarmCounter:
      if (!need_channels(1) || channels[0].kind != DaqChannel::Kind::kCounter)
        return fail(daq_status::kInvalidAttributeValue, "disarm needs a counter channel");
      board->disarm_counter(channels[0].index);
      return r;
    case wire::DaqOp::kStartClock:
      if (channels.empty() || q.period_ns == 0)
        return fail(daq_status::kInvalidAttributeValue,
                    fmt::format("{}: a sample clock needs channels and a rate", q.board));
      // The board's limits: 250 kS/s aggregate (4 µs per conversion), and a buffer we can hold.
      if (q.period_ns < kMinConversionNs * channels.size())
        return fail(daq_status::kInvalidAttributeValue,
                    fmt::format("{}: {} channel(s) every {} ns exceeds the PCI-6221's 250 kS/s",
                                q.board, channels.size(), q.period_ns));
      if (q.period_ns > kMaxClockPeriodNs)
        return fail(daq_status::kInvalidAttributeValue,
                    fmt::format("{}: a sample clock period of {} ns is slower than the PCI-6221's "
                                "slowest clock (2^32 "
                                "ticks of its 100 kHz timebase, {} ns)",
                                q.board, q.period_ns, kMaxClockPeriodNs));
      if (q.buffer > kMaxBufferScans || q.count > kMaxBufferScans)
        return fail(daq_status::kInvalidAttributeValue,
                    fmt::format("{}: a buffer of {} scans is more than the emulator holds ({})",
                                q.board, std::max(q.buffer, q.count), kMaxBufferScans));
      if (const std::int32_t st = board->can_start(channels, q.count, q.buffer);
          st == daq_status::kResourceReserved)
        return fail(
            st,
            fmt::format("The specified resource is reserved: another task on {} already uses its "
                        "{} timing (one timed task per subsystem)",
                        q.board, daq::prefix(channels[0].kind)));
      else if (st != daq_status::kOk)
        return fail(st, fmt::format("{}: a buffer of {} scans of {} channel(s) is more than {} MiB",
                                    q.board, std::max(q.buffer, q.count), channels.size(),
                                    Pci6221::kMaxBufferBytes >> 20));
      r.id = board->start_acquisition(channels, world.now(),
                                      SimTime(static_cast<std::int64_t>(q.period_ns)), q.count,
                                      q.buffer, client);
      return r;
    case wire::DaqOp::kFetch: {
      auto f = board->fetch(q.id, q.count);
      if (f.status != daq_status::kOk)
        return fail(
            f.status,
            f.status == daq_status::kSamplesNoLongerAvailable
                ? fmt::format("{}: the buffer overwrote samples that had not been read", q.board)
                : fmt::format("{}: no acquisition {}", q.board, q.id));
      r.values = std::move(f.values);
      r.acquired = f.acquired;
      r.done = f.done ? 1 : 0;
      return r;
    }
    case wire::DaqOp::kStopClock:
      board->stop_acquisition(q.id);
      return r;
    case wire::DaqOp::kReset:
      board->reset();
      world.emit(q.board, "daq_reset", "DAQmxResetDevice");
      return r;
  }
  return fail(daq_status::kInvalidAttributeValue, "unknown operation");
}

}  // namespace hil::emulator
