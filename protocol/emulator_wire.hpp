// SPDX-License-Identifier: MIT
// The bridge <-> emulator wire format: versioned frames, pure encode/decode over bytes.
// Specification: protocol/WIRE.md. Decoders never throw and never read out of bounds.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "protocol/adapter_profile.hpp"
#include "protocol/daq.hpp"
#include "protocol/i2c_message.hpp"

namespace hil::protocol::wire {

inline constexpr std::array<std::uint8_t, 4> kMagic{'H', 'I', 'L', 'B'};
inline constexpr std::uint8_t kVersion = 4;
inline constexpr std::size_t kHeaderSize = 16;
/// Largest payload either side accepts: 42 messages of 8192 bytes plus framing fit easily.
inline constexpr std::uint32_t kMaxPayload = 1u << 20;

enum class MessageType : std::uint8_t {
  kHello = 1,
  kHelloReply = 2,
  kI2cTransfer = 3,
  kI2cReply = 4,
  kError = 5,
  kPing = 6,
  kPong = 7,
  kDaqRequest = 8,
  kDaqReply = 9,
  kSync = 10,
  kSyncReply = 11,
  kNote = 12,
};
inline constexpr std::uint8_t kLastMessageType = 12;

/// A request's `time_ns` meaning "now, by the server's own clock" (wall-clock mode).
inline constexpr std::uint64_t kServerClock = ~std::uint64_t{0};

/// Client -> server, first frame on a connection.
struct Hello {
  std::uint32_t pid = 0;
  std::string client;  ///< Program name, for logs.
  /// A TCP server's token (hil serve's token file; "" for none). Optional on the wire: a Hello
  /// that ends after `client` has none.
  std::string token;
  friend bool operator==(const Hello&, const Hello&) = default;
};

/// One emulated bus as the bridge needs to know it.
struct BusInfo {
  std::uint8_t number = 1;  ///< N of /dev/i2c-N.
  AdapterProfile profile;
  std::string name;  ///< Adapter name shown by `i2cdetect -l`.
  friend bool operator==(const BusInfo& a, const BusInfo& b) {
    return a.number == b.number && a.profile.kind == b.profile.kind &&
           a.profile.clock_hz == b.profile.clock_hz && a.name == b.name;
  }
};

/// One emulated DAQ board.
struct BoardInfo {
  std::string name;          ///< "Dev1"
  std::string product_type;  ///< "PCI-6221"
  std::uint32_t serial_number = 0;
  friend bool operator==(const BoardInfo&, const BoardInfo&) = default;
};

/// How the engine keeps time (docs/architecture.md "Time"; docs/virtual-time.md).
struct TimeConfig {
  /// Unscoped, so the byte compares as a number too (the encoding: WIRE.md "HelloReply").
  enum Mode : std::uint8_t { kWallClock = 0, kVirtual = 1 };
  enum CpuTime : std::uint8_t { kMeasured = 0, kFixedCost = 1 };
  Mode mode = kWallClock;
  std::uint64_t now_ns = 0;        ///< engine time when the HelloReply was made
  std::uint64_t epoch_ns = 0;      ///< virtual CLOCK_REALTIME at engine time 0 (ns since 1970)
  std::uint64_t monotonic_ns = 0;  ///< virtual CLOCK_MONOTONIC at engine time 0
  std::uint64_t duration_ns = 0;   ///< the run's duration (the bridge stops the controller there)
  CpuTime cpu_time = kMeasured;    ///< measured thread CPU time, or a fixed cost per bridge call
  std::uint64_t call_cost_ns = 0;  ///< the fixed cost (kFixedCost)
  double cpu_scale = 1.0;          ///< charged time = cpu_scale × (measured CPU | fixed cost)
  /// Virtual time runs at most `pace` × real time, so a person can watch (`hil run --pace`);
  /// 0: as fast as it goes. It changes when things happen in real time, never in engine time.
  double pace = 0.0;
  friend bool operator==(const TimeConfig&, const TimeConfig&) = default;
};

struct HelloReply {
  std::string server;  ///< Scenario name.
  std::vector<BusInfo> buses;
  std::vector<BoardInfo> boards;
  TimeConfig time;
  friend bool operator==(const HelloReply&, const HelloReply&) = default;
};

/// One I2C transaction. Read messages travel as lengths only.
struct I2cTransfer {
  std::uint8_t bus = 1;
  std::vector<I2cMessage> messages;
  std::uint64_t time_ns = kServerClock;  ///< engine time the request is made at (virtual time)
  /// 1: the first request since the controller's clock moved by a wait (virtual time; loop faults)
  std::uint8_t after_wait = 0;
  friend bool operator==(const I2cTransfer&, const I2cTransfer&) = default;
};

struct I2cReply {
  I2cStatus status = I2cStatus::kOk;
  std::uint64_t bus_time_ns = 0;  ///< Modelled time the transaction occupied the bus.
  std::uint64_t hold_ns = 0;      ///< How long after sending the request the reply is due.
  /// Data of each read message, in order; empty unless status is kOk.
  std::vector<std::vector<std::uint8_t>> read_data;
  friend bool operator==(const I2cReply&, const I2cReply&) = default;
};

struct ErrorReply {
  std::uint16_t code = 0;  ///< An errno value.
  std::string message;
  friend bool operator==(const ErrorReply&, const ErrorReply&) = default;
};

struct Ping {
  std::vector<std::uint8_t> payload;
  friend bool operator==(const Ping&, const Ping&) = default;
};
struct Pong {
  std::vector<std::uint8_t> payload;
  friend bool operator==(const Pong&, const Pong&) = default;
};

/// One channel of a DAQ operation (the vocabulary: protocol/daq.hpp; the bytes: WIRE.md).
struct DaqChannelSpec {
  daq::ChannelKind kind = daq::ChannelKind::kAi;
  std::uint8_t index = 0;                            ///< ai0..15, ao0..1, ctr0..1, port0
  daq::AiTerminal terminal = daq::AiTerminal::kRse;  ///< AI only
  std::uint8_t range = 0;                            ///< AI: 0 ±10 V, 1 ±5 V, 2 ±1 V, 3 ±0.2 V
  std::uint32_t value = 0;                           ///< write operations: the raw code / levels
  friend bool operator==(const DaqChannelSpec&, const DaqChannelSpec&) = default;
};

/// Counter programming (DaqOp::kArmCounter).
struct DaqCounterSetup {
  daq::CounterMode mode = daq::CounterMode::kX4;
  std::uint8_t a_pfi = 8, b_pfi = 10, z_pfi = 9;
  std::uint8_t z_enable = 0;
  daq::IndexPhase z_phase = daq::IndexPhase::kAHighBHigh;
  daq::CountDirection direction = daq::CountDirection::kUp;  ///< edge counting
  std::uint8_t falling = 0;                                  ///< edge counting on falling edges
  std::uint32_t z_value = 0, initial = 0;
  friend bool operator==(const DaqCounterSetup&, const DaqCounterSetup&) = default;
};

enum class DaqOp : std::uint8_t {
  kSample = 1,         ///< read `channels` now → one value each
  kWrite = 2,          ///< write each channel's value (AO code, DIO levels)
  kArmCounter = 3,     ///< channels[0] is the counter; `counter` its setup
  kDisarmCounter = 4,  ///< channels[0] is the counter
  kStartClock = 5,     ///< sample `channels` every `period_ns` (`count` scans, 0 = continuous into
                       ///< `buffer`) → id
  kFetch = 6,          ///< take up to `count` scans of acquisition `id`
  kStopClock = 7,      ///< stop acquisition `id`
  kReset = 8,          ///< DAQmxResetDevice
  kSetDio = 9,         ///< channels[0].value = output mask of port 0
};
inline constexpr std::uint8_t kLastDaqOp = 9;

struct DaqRequest {
  DaqOp op = DaqOp::kSample;
  std::string board;  ///< "Dev1"
  std::uint32_t id = 0;
  std::uint64_t period_ns = 0, count = 0, buffer = 0;
  DaqCounterSetup counter;
  std::vector<DaqChannelSpec> channels;  ///< at most 255
  std::uint64_t time_ns = kServerClock;  ///< engine time the request is made at (virtual time)
  std::uint8_t after_wait = 0;           ///< as I2cTransfer::after_wait
  friend bool operator==(const DaqRequest&, const DaqRequest&) = default;
};

struct DaqReply {
  std::int32_t status = 0;    ///< 0, or a negative NI-DAQmx status code (daq::status)
  std::uint64_t time_ns = 0;  ///< engine time the operation happened at
  std::uint64_t hold_ns = 0;  ///< how long after sending the request the reply is due (loop faults)
  std::uint32_t id = 0;       ///< acquisition id (kStartClock)
  std::uint64_t acquired = 0;  ///< scans taken so far (kFetch)
  std::uint8_t done = 0;       ///< finite acquisition complete and drained (kFetch)
  std::vector<std::uint32_t> values;
  std::string message;  ///< names the item on error
  friend bool operator==(const DaqReply&, const DaqReply&) = default;
};

/// Virtual time: the client's clock reached `time_ns` (it slept, or it is leaving); the server
/// advances the World to it and answers with SyncReply.
struct Sync {
  std::uint64_t time_ns = 0;
  friend bool operator==(const Sync&, const Sync&) = default;
};
struct SyncReply {
  std::uint64_t time_ns = 0;  ///< engine time after the advance
  friend bool operator==(const SyncReply&, const SyncReply&) = default;
};

/// Something the bridge did that belongs in the run's record (events.jsonl): an NI-DAQmx error
/// the library returned to the controller, a call virtual time refused. The server records it
/// as an event of source "bridge" at `time_ns` and answers with SyncReply.
struct Note {
  std::uint64_t time_ns = kServerClock;
  std::string kind;    ///< "daqmx_error", "refused"
  std::string detail;  ///< for people
  friend bool operator==(const Note&, const Note&) = default;
};

using Body = std::variant<Hello, HelloReply, I2cTransfer, I2cReply, ErrorReply, Ping, Pong,
                          DaqRequest, DaqReply, Sync, SyncReply, Note>;

struct Frame {
  std::uint32_t seq = 0;
  Body body;
  friend bool operator==(const Frame&, const Frame&) = default;
};

struct Header {
  MessageType type = MessageType::kPing;
  std::uint32_t seq = 0;
  std::uint32_t length = 0;  ///< Payload bytes that follow the header.
};

/// Appends the encoded frame to `out`.
void encode(const Frame& frame, std::vector<std::uint8_t>& out);
/// The same, for a body and sequence number held separately (no Frame copy needed).
void encode(std::uint32_t seq, const Body& body, std::vector<std::uint8_t>& out);
std::vector<std::uint8_t> encode(const Frame& frame);

/// Parses a 16-byte header. On failure returns std::nullopt and says why in `error`.
std::optional<Header> decode_header(std::span<const std::uint8_t> bytes, std::string& error);
/// Parses a payload of the given type; rejects trailing bytes and out-of-range values.
std::optional<Body> decode_body(MessageType type, std::span<const std::uint8_t> payload,
                                std::string& error);
/// Parses exactly one whole frame (header + payload).
std::optional<Frame> decode_frame(std::span<const std::uint8_t> bytes, std::string& error);

}  // namespace hil::protocol::wire
