// SPDX-License-Identifier: MIT
#include "protocol/emulator_wire.hpp"

#include <bit>

#include <algorithm>
#include <cstring>

namespace hil::protocol::wire {
namespace {

class Writer {
 public:
  explicit Writer(std::vector<std::uint8_t>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void bytes(std::span<const std::uint8_t> b) { out_.insert(out_.end(), b.begin(), b.end()); }
  void str(const std::string& s) {
    const auto n = static_cast<std::uint16_t>(std::min<std::size_t>(s.size(), 0xFFFF));
    u16(n);
    out_.insert(out_.end(), s.begin(), s.begin() + n);
  }
  std::size_t size() const { return out_.size(); }
  void patch_u32(std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>& out_;
};

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> in) : in_(in) {}
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == in_.size(); }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::vector<std::uint8_t> bytes(std::size_t n) {
    if (!take(n)) return {};
    return {in_.begin() + static_cast<std::ptrdiff_t>(pos_ - n),
            in_.begin() + static_cast<std::ptrdiff_t>(pos_)};
  }
  std::string str() {
    const std::size_t n = u16();
    if (!take(n)) return {};
    return {reinterpret_cast<const char*>(in_.data()) + pos_ - n, n};
  }

 private:
  bool take(std::size_t n) {
    if (!ok_ || in_.size() - pos_ < n) {
      ok_ = false;
      return false;
    }
    pos_ += n;
    return true;
  }
  std::uint64_t le(int n) {
    if (!take(static_cast<std::size_t>(n))) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= std::uint64_t{in_[pos_ - n + i]} << (8 * i);
    return v;
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

MessageType type_of(const Body& body) {
  return std::visit(
      [](const auto& b) {
        using T = std::decay_t<decltype(b)>;
        if constexpr (std::is_same_v<T, Hello>)
          return MessageType::kHello;
        else if constexpr (std::is_same_v<T, HelloReply>)
          return MessageType::kHelloReply;
        else if constexpr (std::is_same_v<T, I2cTransfer>)
          return MessageType::kI2cTransfer;
        else if constexpr (std::is_same_v<T, I2cReply>)
          return MessageType::kI2cReply;
        else if constexpr (std::is_same_v<T, ErrorReply>)
          return MessageType::kError;
        else if constexpr (std::is_same_v<T, Ping>)
          return MessageType::kPing;
        else if constexpr (std::is_same_v<T, DaqRequest>)
          return MessageType::kDaqRequest;
        else if constexpr (std::is_same_v<T, DaqReply>)
          return MessageType::kDaqReply;
        else if constexpr (std::is_same_v<T, Sync>)
          return MessageType::kSync;
        else if constexpr (std::is_same_v<T, SyncReply>)
          return MessageType::kSyncReply;
        else if constexpr (std::is_same_v<T, Note>)
          return MessageType::kNote;
        else
          return MessageType::kPong;
      },
      body);
}

void encode_body(Writer& w, const Body& body) {
  std::visit(
      [&w](const auto& b) {
        using T = std::decay_t<decltype(b)>;
        if constexpr (std::is_same_v<T, Hello>) {
          w.u32(b.pid);
          w.str(b.client);
          if (!b.token.empty()) w.str(b.token);
        } else if constexpr (std::is_same_v<T, HelloReply>) {
          w.str(b.server);
          w.u8(static_cast<std::uint8_t>(b.buses.size()));
          for (const BusInfo& bus : b.buses) {
            w.u8(bus.number);
            w.u8(static_cast<std::uint8_t>(bus.profile.kind));
            w.u32(bus.profile.clock_hz);
            w.str(bus.name);
          }
          w.u8(static_cast<std::uint8_t>(b.boards.size()));
          for (const BoardInfo& board : b.boards) {
            w.str(board.name);
            w.str(board.product_type);
            w.u32(board.serial_number);
          }
          const TimeConfig& t = b.time;
          w.u8(static_cast<std::uint8_t>(t.mode));
          w.u64(t.now_ns);
          w.u64(t.epoch_ns);
          w.u64(t.monotonic_ns);
          w.u64(t.duration_ns);
          w.u8(static_cast<std::uint8_t>(t.cpu_time));
          w.u64(t.call_cost_ns);
          w.u64(std::bit_cast<std::uint64_t>(t.cpu_scale));
          w.u64(std::bit_cast<std::uint64_t>(t.pace));
        } else if constexpr (std::is_same_v<T, I2cTransfer>) {
          w.u64(b.time_ns);
          w.u8(b.after_wait);
          w.u8(b.bus);
          w.u8(static_cast<std::uint8_t>(b.messages.size()));
          for (const I2cMessage& m : b.messages) {
            w.u16(m.address);
            w.u16(m.flags);
            w.u16(static_cast<std::uint16_t>(m.data.size()));
            if (!m.is_read()) w.bytes(m.data);
          }
        } else if constexpr (std::is_same_v<T, I2cReply>) {
          w.u8(static_cast<std::uint8_t>(b.status));
          w.u64(b.bus_time_ns);
          w.u64(b.hold_ns);
          w.u8(static_cast<std::uint8_t>(b.read_data.size()));
          for (const auto& d : b.read_data) {
            w.u16(static_cast<std::uint16_t>(d.size()));
            w.bytes(d);
          }
        } else if constexpr (std::is_same_v<T, ErrorReply>) {
          w.u16(b.code);
          w.str(b.message);
        } else if constexpr (std::is_same_v<T, DaqRequest>) {
          w.u64(b.time_ns);
          w.u8(b.after_wait);
          w.u8(static_cast<std::uint8_t>(b.op));
          w.str(b.board);
          w.u32(b.id);
          w.u64(b.period_ns);
          w.u64(b.count);
          w.u64(b.buffer);
          const DaqCounterSetup& c = b.counter;
          w.u8(static_cast<std::uint8_t>(c.mode));
          for (std::uint8_t v : {c.a_pfi, c.b_pfi, c.z_pfi, c.z_enable}) w.u8(v);
          w.u8(static_cast<std::uint8_t>(c.z_phase));
          w.u8(static_cast<std::uint8_t>(c.direction));
          w.u8(c.falling);
          w.u32(c.z_value);
          w.u32(c.initial);
          w.u8(static_cast<std::uint8_t>(b.channels.size()));
          for (const DaqChannelSpec& ch : b.channels) {
            w.u8(static_cast<std::uint8_t>(ch.kind));
            w.u8(ch.index);
            w.u8(static_cast<std::uint8_t>(ch.terminal));
            w.u8(ch.range);
            w.u32(ch.value);
          }
        } else if constexpr (std::is_same_v<T, DaqReply>) {
          w.u32(static_cast<std::uint32_t>(b.status));
          w.u64(b.time_ns);
          w.u64(b.hold_ns);
          w.u32(b.id);
          w.u64(b.acquired);
          w.u8(b.done);
          w.u32(static_cast<std::uint32_t>(b.values.size()));
          for (std::uint32_t v : b.values) w.u32(v);
          w.str(b.message);
        } else if constexpr (std::is_same_v<T, Sync> || std::is_same_v<T, SyncReply>) {
          w.u64(b.time_ns);
        } else if constexpr (std::is_same_v<T, Note>) {
          w.u64(b.time_ns);
          w.str(b.kind);
          w.str(b.detail);
        } else {
          w.bytes(b.payload);
        }
      },
      body);
}

}  // namespace

void encode(std::uint32_t seq, const Body& body, std::vector<std::uint8_t>& out) {
  Writer w(out);
  const std::size_t start = w.size();
  w.bytes(kMagic);
  w.u8(kVersion);
  w.u8(static_cast<std::uint8_t>(type_of(body)));
  w.u16(0);
  w.u32(seq);
  w.u32(0);  // length, patched below
  encode_body(w, body);
  w.patch_u32(start + 12, static_cast<std::uint32_t>(w.size() - start - kHeaderSize));
}

void encode(const Frame& frame, std::vector<std::uint8_t>& out) {
  encode(frame.seq, frame.body, out);
}

std::vector<std::uint8_t> encode(const Frame& frame) {
  std::vector<std::uint8_t> out;
  encode(frame, out);
  return out;
}

std::optional<Header> decode_header(std::span<const std::uint8_t> bytes, std::string& error) {
  if (bytes.size() < kHeaderSize) {
    error = "short header";
    return std::nullopt;
  }
  if (!std::equal(kMagic.begin(), kMagic.end(), bytes.begin())) {
    error = "bad magic";
    return std::nullopt;
  }
  if (bytes[4] != kVersion) {
    error = "unsupported wire version " + std::to_string(bytes[4]);
    return std::nullopt;
  }
  const std::uint8_t type = bytes[5];
  if (type < 1 || type > kLastMessageType) {
    error = "unknown message type " + std::to_string(type);
    return std::nullopt;
  }
  if (bytes[6] != 0 || bytes[7] != 0) {
    error = "reserved header bits set";
    return std::nullopt;
  }
  Reader r(bytes.subspan(8, 8));
  Header h;
  h.type = static_cast<MessageType>(type);
  h.seq = r.u32();
  h.length = r.u32();
  if (h.length > kMaxPayload) {
    error = "payload length " + std::to_string(h.length) + " exceeds limit";
    return std::nullopt;
  }
  return h;
}

std::optional<Body> decode_body(MessageType type, std::span<const std::uint8_t> payload,
                                std::string& error) {
  Reader r(payload);
  Body body;
  switch (type) {
    case MessageType::kHello: {
      Hello h;
      h.pid = r.u32();
      h.client = r.str();
      if (!r.at_end()) h.token = r.str();
      body = std::move(h);
      break;
    }
    case MessageType::kHelloReply: {
      HelloReply h;
      h.server = r.str();
      const std::uint8_t n = r.u8();
      for (std::uint8_t i = 0; i < n && r.ok(); ++i) {
        BusInfo bus;
        bus.number = r.u8();
        const std::uint8_t kind = r.u8();
        if (kind > kLastAdapterKind) {
          error = "unknown adapter kind " + std::to_string(kind);
          return std::nullopt;
        }
        bus.profile.kind = static_cast<AdapterKind>(kind);
        bus.profile.clock_hz = r.u32();
        bus.name = r.str();
        h.buses.push_back(std::move(bus));
      }
      const std::uint8_t nb = r.u8();
      for (std::uint8_t i = 0; i < nb && r.ok(); ++i) {
        BoardInfo board;
        board.name = r.str();
        board.product_type = r.str();
        board.serial_number = r.u32();
        h.boards.push_back(std::move(board));
      }
      TimeConfig& t = h.time;
      t.mode = static_cast<TimeConfig::Mode>(r.u8());
      t.now_ns = r.u64();
      t.epoch_ns = r.u64();
      t.monotonic_ns = r.u64();
      t.duration_ns = r.u64();
      t.cpu_time = static_cast<TimeConfig::CpuTime>(r.u8());
      t.call_cost_ns = r.u64();
      t.cpu_scale = std::bit_cast<double>(r.u64());
      t.pace = std::bit_cast<double>(r.u64());
      if (t.mode > TimeConfig::kVirtual || t.cpu_time > TimeConfig::kFixedCost) {
        error = "unknown time mode";
        return std::nullopt;
      }
      if (!(t.cpu_scale >= 0.0 && t.cpu_scale <= 1e6)) {
        error = "cpu_scale out of range";
        return std::nullopt;
      }
      if (!(t.pace >= 0.0 && t.pace <= 1e6)) {
        error = "pace out of range";
        return std::nullopt;
      }
      body = std::move(h);
      break;
    }
    case MessageType::kI2cTransfer: {
      I2cTransfer t;
      t.time_ns = r.u64();
      t.after_wait = r.u8();
      if (t.after_wait > 1) {
        error = "after_wait " + std::to_string(t.after_wait) + " is not 0 or 1";
        return std::nullopt;
      }
      t.bus = r.u8();
      const std::uint8_t n = r.u8();
      if (n == 0 || n > kMaxMessages) {
        error =
            "message count " + std::to_string(n) + " outside 1.." + std::to_string(kMaxMessages);
        return std::nullopt;
      }
      std::size_t total = 0;
      for (std::uint8_t i = 0; i < n && r.ok(); ++i) {
        I2cMessage m;
        m.address = r.u16();
        m.flags = r.u16();
        const std::uint16_t len = r.u16();
        if (len > kMaxMessageLength) {
          error = "message length " + std::to_string(len) + " exceeds 8192";
          return std::nullopt;
        }
        total += len;
        if (m.is_read())
          m.data.assign(len, 0);
        else
          m.data = r.bytes(len);
        t.messages.push_back(std::move(m));
      }
      if (total > kMaxPayload) {
        error = "transfer too large";
        return std::nullopt;
      }
      body = std::move(t);
      break;
    }
    case MessageType::kI2cReply: {
      I2cReply rep;
      const std::uint8_t status = r.u8();
      if (status > kLastI2cStatus) {
        error = "unknown status " + std::to_string(status);
        return std::nullopt;
      }
      rep.status = static_cast<I2cStatus>(status);
      rep.bus_time_ns = r.u64();
      rep.hold_ns = r.u64();
      const std::uint8_t n = r.u8();
      if (n > kMaxMessages) {
        error = "too many read buffers";
        return std::nullopt;
      }
      for (std::uint8_t i = 0; i < n && r.ok(); ++i) {
        const std::uint16_t len = r.u16();
        if (len > kMaxMessageLength + 1) {
          error = "read buffer too long";
          return std::nullopt;
        }
        rep.read_data.push_back(r.bytes(len));
      }
      body = std::move(rep);
      break;
    }
    case MessageType::kError: {
      ErrorReply e;
      e.code = r.u16();
      e.message = r.str();
      body = std::move(e);
      break;
    }
    case MessageType::kDaqRequest: {
      DaqRequest q;
      q.time_ns = r.u64();
      q.after_wait = r.u8();
      if (q.after_wait > 1) {
        error = "after_wait " + std::to_string(q.after_wait) + " is not 0 or 1";
        return std::nullopt;
      }
      const std::uint8_t op = r.u8();
      if (op < 1 || op > kLastDaqOp) {
        error = "unknown DAQ operation " + std::to_string(op);
        return std::nullopt;
      }
      q.op = static_cast<DaqOp>(op);
      q.board = r.str();
      q.id = r.u32();
      q.period_ns = r.u64();
      q.count = r.u64();
      q.buffer = r.u64();
      DaqCounterSetup& c = q.counter;
      // Any byte is kept (the service rejects what is no mode, phase or direction).
      c.mode = static_cast<daq::CounterMode>(r.u8());
      for (std::uint8_t* v : {&c.a_pfi, &c.b_pfi, &c.z_pfi, &c.z_enable}) *v = r.u8();
      c.z_phase = static_cast<daq::IndexPhase>(r.u8());
      c.direction = static_cast<daq::CountDirection>(r.u8());
      c.falling = r.u8();
      c.z_value = r.u32();
      c.initial = r.u32();
      const std::uint8_t n = r.u8();
      for (std::uint8_t i = 0; i < n && r.ok(); ++i) {
        DaqChannelSpec ch;
        ch.kind = static_cast<daq::ChannelKind>(r.u8());  // any byte; the service checks valid()
        ch.index = r.u8();
        ch.terminal = static_cast<daq::AiTerminal>(r.u8());
        ch.range = r.u8();
        ch.value = r.u32();
        q.channels.push_back(ch);
      }
      body = std::move(q);
      break;
    }
    case MessageType::kDaqReply: {
      DaqReply rep;
      rep.status = static_cast<std::int32_t>(r.u32());
      rep.time_ns = r.u64();
      rep.hold_ns = r.u64();
      rep.id = r.u32();
      rep.acquired = r.u64();
      rep.done = r.u8();
      const std::uint32_t n = r.u32();
      if (n > kMaxPayload / 4) {
        error = "too many DAQ values";
        return std::nullopt;
      }
      rep.values.reserve(
          std::min<std::uint32_t>(n, static_cast<std::uint32_t>(payload.size() / 4)));
      for (std::uint32_t i = 0; i < n && r.ok(); ++i) rep.values.push_back(r.u32());
      rep.message = r.str();
      body = std::move(rep);
      break;
    }
    case MessageType::kSync:
      body = Sync{r.u64()};
      break;
    case MessageType::kSyncReply:
      body = SyncReply{r.u64()};
      break;
    case MessageType::kNote: {
      Note n;
      n.time_ns = r.u64();
      n.kind = r.str();
      n.detail = r.str();
      body = std::move(n);
      break;
    }
    case MessageType::kPing:
      body = Ping{{payload.begin(), payload.end()}};
      return body;
    case MessageType::kPong:
      body = Pong{{payload.begin(), payload.end()}};
      return body;
    default:
      error = "unknown message type";
      return std::nullopt;
  }
  if (!r.ok()) {
    error = "truncated payload";
    return std::nullopt;
  }
  if (!r.at_end()) {
    error = "trailing bytes in payload";
    return std::nullopt;
  }
  return body;
}

std::optional<Frame> decode_frame(std::span<const std::uint8_t> bytes, std::string& error) {
  const auto header = decode_header(bytes, error);
  if (!header) return std::nullopt;
  if (bytes.size() - kHeaderSize != header->length) {
    error = "frame length mismatch";
    return std::nullopt;
  }
  auto body = decode_body(header->type, bytes.subspan(kHeaderSize), error);
  if (!body) return std::nullopt;
  return Frame{header->seq, std::move(*body)};
}

}  // namespace hil::protocol::wire
