// SPDX-License-Identifier: MIT
#include "emulator/engine.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "emulator/bus_decode.hpp"
#include "emulator/daq_service.hpp"
#include "emulator/recorder.hpp"
#include "protocol/pcap.hpp"

namespace hil::emulator {

namespace wire = protocol::wire;

namespace {

/// hil exec's notes on the program it runs (client_start, client_exit): at the server's time,
/// outside the clock's ownership.
template <typename T>
bool watch_note(const T& body) {
  if constexpr (std::is_same_v<T, wire::Note>)
    return body.time_ns == wire::kServerClock &&
           (body.kind == "client_start" || body.kind == "client_exit");
  else
    return false;
}

double seconds(SimTime t) { return static_cast<double>(t.count()) * 1e-9; }

constexpr const char* kClockTaken =
    "virtual time: another process owns the engine's clock; one controller process at a time (use "
    "wall time for "
    "several)";
constexpr const char* kBadClientExit =
    "a client_start or client_exit note needs a JSON object {\"pid\": N, \"program\": \"...\"} "
    "(client_exit: and "
    "\"exit_code\": N or \"signal\": \"SIG...\")";

}  // namespace

std::string printable(std::string_view text, std::size_t most) {
  std::string out;
  for (const char c : text.substr(0, most)) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\\')
      out += "\\\\";
    else if (u < 0x20 || u == 0x7F)
      out += fmt::format("\\x{:02x}", u);
    else
      out += c;
  }
  if (text.size() > most) out += fmt::format("… ({} bytes)", text.size());
  return out;
}

// --- pacing -------------------------------------------------------------------------------

void PacingStats::note(std::uint64_t key, SimTime t, const std::function<std::string()>& describe) {
  // A client writing to ever new registers must not grow the server without bound.
  constexpr std::uint64_t kOthers = ~std::uint64_t{0};
  if (series_.size() >= kMaxSeries && !series_.contains(key)) key = kOthers;
  Series& s = series_[key];
  if (s.times.empty()) s.what = key == kOthers ? "other requests" : describe();
  if (s.times.size() < (1u << 22)) s.times.push_back(t.count());
}

const PacingStats::Series* PacingStats::loop() const {
  const Series* loop = nullptr;
  for (const auto& [key, s] : series_)
    if (loop == nullptr || s.times.size() > loop->times.size()) loop = &s;
  return loop;
}

nlohmann::json PacingStats::summary() const {
  const Series* loop = this->loop();
  if (loop == nullptr || loop->times.size() < 3) return nlohmann::json::object();
  std::vector<double> periods;
  periods.reserve(loop->times.size() - 1);
  for (std::size_t i = 1; i < loop->times.size(); ++i)
    periods.push_back(static_cast<double>(loop->times[i] - loop->times[i - 1]) * 1e-6);
  std::vector<double> sorted = periods;
  std::sort(sorted.begin(), sorted.end());
  auto pct = [&](double p) {
    const auto i =
        static_cast<std::size_t>(std::llround(p * static_cast<double>(sorted.size() - 1)));
    return sorted[std::min(i, sorted.size() - 1)];
  };
  const double median = pct(0.5);
  std::size_t late = 0;
  double sum = 0;
  for (double p : periods) {
    sum += p;
    if (p > kLateFactor * median) ++late;
  }
  return nlohmann::json{{"loop_request", loop->what},
                        {"loops", periods.size()},
                        {"period_ms",
                         {{"min", sorted.front()},
                          {"p50", median},
                          {"p90", pct(0.9)},
                          {"p99", pct(0.99)},
                          {"max", sorted.back()},
                          {"mean", sum / static_cast<double>(periods.size())}}},
                        {"late", late},
                        {"late_rule", "a period longer than 1.5 x the median period"}};
}

// --- engine -------------------------------------------------------------------------------

Engine::Engine(const Scenario& scenario, EngineOptions options)
    : scenario_(scenario), options_(std::move(options)), start_(std::chrono::steady_clock::now()) {
  max_jump_ =
      SimTime(static_cast<std::int64_t>(std::llround(scenario_.max_request_advance_s * 1e9)));
  if (options_.start) start_ = *options_.start;
  if (options_.replay_faults) {
    world_ =
        std::make_unique<World>(scenario_, read_fault_replay(*options_.replay_faults, scenario_));
  } else {
    world_ = std::make_unique<World>(scenario_);
  }
  virtual_ = scenario_.time_mode == "virtual";
  duration_ = SimTime(static_cast<std::int64_t>(std::llround(scenario_.duration_s * 1e9)));
  if (virtual_) {
    epoch_ns_ = scenario_.epoch_ns;
  } else {
    timespec rt{};
    clock_gettime(CLOCK_REALTIME, &rt);
    epoch_ns_ = static_cast<std::uint64_t>(rt.tv_sec) * 1'000'000'000ull +
                static_cast<std::uint64_t>(rt.tv_nsec);
  }
  if (options_.pcap_path) {
    pcap_.emplace(*options_.pcap_path);
    // The epoch in the file: a reader (hil run after a crash) can turn timestamps into engine time.
    const auto header =
        protocol::pcap::file_header("hil-bridge", "emulated I2C buses",
                                    fmt::format("hil-bridge run {}: timestamps are CLOCK_REALTIME "
                                                "of the run; engine time 0 is epoch_ns={}",
                                                scenario_.name, epoch_ns_),
                                    device_map_text(bus_devices(scenario_)));
    pcap_->append(std::string_view(reinterpret_cast<const char*>(header.data()), header.size()),
                  0.0);
    pcap_->flush();
  }
  if (options_.events_path) events_.emplace(*options_.events_path);
  world_->on_event([this](const Event& e) { write_event(e); });
  if (FaultInjector* f = world_->faults()) {
    // Only a run with faults has the file (a run without has nothing to record in it).
    if (options_.faults_path) faults_.emplace(*options_.faults_path);
    f->on_record([this](const FaultRecord& r) { write_fault(r); });
  }
  if (options_.trace_path) {
    recorder_ = std::make_unique<Recorder>(*world_, *options_.trace_path);
    if (options_.stop_at_duration)
      recorder_->set_end(duration_);  // a plain server traces until stopped
    const bool file = options_.mcap_path && scenario_.trace_mcap;
    if (file || options_.live) {
      mcap_ = std::make_unique<McapLog>(file ? options_.mcap_path : std::nullopt, *world_,
                                        recorder_->column_names(), epoch_ns_, options_.live);
      recorder_->on_row(
          [this](const Recorder::Row& row) { mcap_->row(row.t.count(), row.values, row.text); });
    }
  }
}

Engine::~Engine() {
  flush();
  world_->on_event({});
  if (FaultInjector* f = world_->faults()) f->on_record({});
  recorder_.reset();
  finish_files();
  mcap_.reset();
}

void Engine::finish_files() {
  if (!mcap_) return;
  if (const PacingStats::Series* loop = pacing_.loop(); loop != nullptr && loop->times.size() >= 3)
    mcap_->loop(loop->what, loop->times, PacingStats::kLateFactor);
  mcap_->finish();
}

SimTime Engine::wall_now() const {
  return std::chrono::duration_cast<SimTime>(std::chrono::steady_clock::now() - start_);
}

wire::HelloReply Engine::hello() const {
  wire::HelloReply h{scenario_.name, world_->bus_info(), board_info(*world_), {}};
  wire::TimeConfig& t = h.time;
  t.mode = virtual_ ? wire::TimeConfig::kVirtual : wire::TimeConfig::kWallClock;
  t.now_ns = static_cast<std::uint64_t>(virtual_ ? world_->now().count() : wall_now().count());
  t.epoch_ns = epoch_ns_;
  t.monotonic_ns = kVirtualMonotonicBaseNs;
  t.duration_ns = options_.stop_at_duration ? static_cast<std::uint64_t>(duration_.count()) : 0;
  t.cpu_time =
      scenario_.cpu_time == "fixed" ? wire::TimeConfig::kFixedCost : wire::TimeConfig::kMeasured;
  t.call_cost_ns = scenario_.call_cost_ns;
  t.cpu_scale = scenario_.cpu_scale;
  t.pace = virtual_ ? options_.pace : 0.0;
  return h;
}

SimTime Engine::request_time(std::uint64_t time_ns) const {
  if (!virtual_) return wall_now();
  if (time_ns == wire::kServerClock) return world_->now();
  return SimTime(static_cast<std::int64_t>(
      std::min<std::uint64_t>(time_ns, std::numeric_limits<std::int64_t>::max())));
}

void Engine::tick() {
  if (!virtual_) world_->advance_to(wall_now());
}

void Engine::record_transfer(std::uint8_t bus, std::span<const protocol::I2cMessage> messages,
                             const TransferResult& result) {
  using protocol::I2cStatus;
  const bool ok = result.status == I2cStatus::kOk;
  if (pcap_ && result.on_wire) {
    record_.clear();
    const std::uint64_t ts = epoch_ns_ + static_cast<std::uint64_t>(world_->now().count());
    // What went on the wire: every message up to the one that failed, that one cut where the
    // wire stopped (no read data that was never returned), with what happened as its comment.
    const std::size_t last =
        ok ? messages.size() : std::min(result.failed_message + 1, messages.size());
    for (std::size_t i = 0; i < last; ++i) {
      const auto& m = messages[i];
      if (ok || i < result.failed_message) {
        protocol::pcap::append_message(record_, ts, bus, m);
        if (mcap_) mcap_->bus_message(world_->now().count(), bus, m, m.data.size(), {});
        continue;
      }
      std::string comment;
      switch (result.status) {
        case I2cStatus::kAddressNack:
          comment = fmt::format("address NACK: nothing acknowledged 0x{:02x} ({}); STOP", m.address,
                                m.is_read() ? "read" : "write");
          break;
        case I2cStatus::kDataNack:
          comment = fmt::format("data NACK: byte {} of {} refused by 0x{:02x}; STOP",
                                result.failed_bytes, m.data.size(), m.address);
          break;
        case I2cStatus::kBadLength:
          comment = fmt::format("SMBus block count {} is outside 1..32; the adapter stopped",
                                m.data.empty() ? 0 : m.data[0]);
          break;
        default:
          comment = fmt::format("transfer failed: {}", protocol::to_string(result.status));
          break;
      }
      if (!result.fault.empty())
        comment += fmt::format(" (injected by fault \"{}\")", result.fault);
      protocol::pcap::append_message(record_, ts, bus, m, result.failed_bytes, comment);
      if (mcap_) mcap_->bus_message(world_->now().count(), bus, m, result.failed_bytes, comment);
    }
    pcap_->append(std::string_view(reinterpret_cast<const char*>(record_.data()), record_.size()),
                  seconds(world_->now()));
  }
  if (!ok && !messages.empty()) {
    const auto& m = messages[std::min(result.failed_message, messages.size() - 1)];
    const bool nack =
        result.status == I2cStatus::kAddressNack || result.status == I2cStatus::kDataNack;
    const std::uint64_t key =
        (std::uint64_t{m.address} << 8) | static_cast<std::uint8_t>(result.status);
    std::string detail =
        fmt::format("{} at 0x{:02x} ({} of {} byte(s), message {} of {})",
                    protocol::to_string(result.status), m.address, m.is_read() ? "read" : "write",
                    m.data.size(), result.failed_message + 1, messages.size());
    if (!result.fault.empty()) detail += fmt::format(" [fault \"{}\"]", result.fault);
    note_failure(fmt::format("i2c-{}", bus), nack ? "i2c_nack" : "i2c_error", key,
                 std::move(detail));
  }
}

void Engine::note_failure(const std::string& source, std::string_view kind, std::uint64_t key,
                          std::string detail) {
  // The summary's per-source totals, keyed by what failed (one entry per address and status).
  ++failure_totals_[source + ": " + detail.substr(0, detail.find(" ("))];
  FailureCount& c = failures_[{source, key}];
  ++c.count;
  const SimTime now = world_->now();
  if (c.count > 10 && c.last_event.count() >= 0 && now - c.last_event < std::chrono::seconds(1))
    return;
  c.last_event = now;
  if (c.count > 10) detail += fmt::format(" [{} so far; after 10, one event per second]", c.count);
  world_->emit(source, kind, std::move(detail));
}

void Engine::write_event(const Event& e) {
  if (events_ || mcap_) {
    const std::string line =
        nlohmann::json{
            {"t", seconds(e.time)}, {"source", e.source}, {"kind", e.kind}, {"detail", e.detail}}
            .dump() +
        "\n";
    if (events_) {
      events_->append(line, seconds(e.time));
      events_->flush();  // rare, and the record a user looks for first
    }
    if (mcap_) mcap_->event(e.time.count(), std::string_view(line).substr(0, line.size() - 1));
  }
  if (options_.on_event) options_.on_event(e);
}

void Engine::write_fault(const FaultRecord& r) {
  if (!faults_ && !mcap_) return;
  const std::string line = fault_record_line(r);
  if (faults_) faults_->append(line + "\n", seconds(r.time));
  if (mcap_) mcap_->fault(r.time.count(), line);
}

void Engine::flush() {
  if (recorder_) recorder_->flush();
  if (pcap_) pcap_->flush();
  if (events_) events_->flush();
  if (faults_) faults_->flush();
  if (mcap_) mcap_->flush();
}

nlohmann::json Engine::files() const {
  nlohmann::json out = nlohmann::json::object();
  auto describe = [&](const RecordFile& f) {
    nlohmann::json j{{"records", f.records_written()},
                     {"complete_until_s", std::max(0.0, f.complete_until())}};
    if (!f.error().empty()) {
      j["error"] = f.error();
      j["records_lost"] = f.records_lost();
    }
    out[f.path().filename().string()] = j;
  };
  if (recorder_) describe(recorder_->trace());
  if (pcap_) describe(*pcap_);
  if (mcap_ && mcap_->file()) describe(*mcap_->file());
  if (events_) describe(*events_);
  if (faults_) describe(*faults_);
  return out;
}

std::string Engine::write_error() const {
  if (recorder_ && !recorder_->trace().error().empty()) return recorder_->trace().error();
  if (pcap_ && !pcap_->error().empty()) return pcap_->error();
  if (events_ && !events_->error().empty()) return events_->error();
  if (faults_ && !faults_->error().empty()) return faults_->error();
  if (mcap_ && mcap_->file() && !mcap_->file()->error().empty()) return mcap_->file()->error();
  return "";
}

std::optional<wire::ErrorReply> Engine::check_timed(std::uint64_t time_ns,
                                                    std::uint64_t client) const {
  if (clock_owner_ && *clock_owner_ != client) return wire::ErrorReply{EBUSY, kClockTaken};
  const SimTime t = request_time(time_ns);
  if (max_jump_ > SimTime{0} && t - world_->now() > max_jump_)
    return wire::ErrorReply{
        EINVAL,
        fmt::format("virtual time: a request at t = {:.3f} s is more than {} s ahead of the "
                    "engine (t = {:.3f} s; [time] max_request_advance_s); refused",
                    seconds(t), seconds(max_jump_), seconds(world_->now()))};
  return std::nullopt;
}

std::optional<SimTime> Engine::long_advance(const wire::Frame& request,
                                            std::uint64_t client) const {
  if (!virtual_) return std::nullopt;
  const std::uint64_t time_ns = std::visit(
      [](const auto& b) -> std::uint64_t {
        using T = std::decay_t<decltype(b)>;
        if constexpr (std::is_same_v<T, wire::I2cTransfer> || std::is_same_v<T, wire::DaqRequest> ||
                      std::is_same_v<T, wire::Sync> || std::is_same_v<T, wire::Note>)
          return b.time_ns;
        else
          return wire::kServerClock;
      },
      request.body);
  if (time_ns == wire::kServerClock || check_timed(time_ns, client))
    return std::nullopt;  // handle() answers
  const SimTime t = request_time(time_ns);
  if (t - world_->now() <= kSliceAhead) return std::nullopt;
  return t;
}

bool Engine::advance_for(SimTime target, std::chrono::nanoseconds budget) {
  const auto until = std::chrono::steady_clock::now() + budget;
  // In steps of 10 ms of engine time, so that a slice ends close to its budget whatever the
  // rig costs per step.
  while (world_->now() < target) {
    world_->advance_to(std::min(target, world_->now() + std::chrono::milliseconds(10)));
    if (std::chrono::steady_clock::now() >= until) break;
  }
  return world_->now() >= target;
}

bool Engine::expire_owner(std::chrono::milliseconds idle) {
  if (!virtual_ || !clock_owner_ || idle.count() <= 0) return false;
  if (std::chrono::steady_clock::now() - owner_seen_ < idle) return false;
  world_->emit("engine", "clock_released",
               fmt::format("client #{} made no request for {:.1f} s of wall time: it no longer "
                           "owns the virtual clock",
                           *clock_owner_, static_cast<double>(idle.count()) * 1e-3));
  clock_owner_.reset();
  return true;
}

void Engine::disconnected(std::uint64_t client) {
  if (clock_owner_ == client) clock_owner_.reset();
  release_client(*world_, client);  // its acquisitions stop with it
}

CallDelay Engine::loop_faults(bool after_wait) {
  // A wake latency: the controller is that late, so its call is served then (the World moves on
  // to it); the reply's hold carries it and any extra CPU onto the controller's clock.
  const CallDelay late = world_->bridge_call(after_wait);
  if (late.before_ns > 0 && !virtual_) {
    // Wall time: the controller waits here, in its call, before it is served (the in-process
    // engine runs in its thread; a served one holds its strand, and other clients wait too).
    std::this_thread::sleep_for(SimTime(late.before_ns));
    world_->advance_to(wall_now());
  } else if (late.before_ns > 0) {
    SimTime to = world_->now() + SimTime(late.before_ns);
    // Virtual time: not past the run's end (the bridge stops the controller's clock there too).
    if (virtual_ && duration_ > SimTime{0}) to = std::min(to, std::max(world_->now(), duration_));
    world_->advance_to(to);
  }
  return late;
}

std::optional<wire::Frame> Engine::handle(wire::Frame&& request, std::uint64_t client) {
  return std::visit(
      [&](auto& body) -> std::optional<wire::Frame> {
        using T = std::decay_t<decltype(body)>;
        if constexpr (std::is_same_v<T, wire::I2cTransfer> || std::is_same_v<T, wire::DaqRequest> ||
                      std::is_same_v<T, wire::Sync> || std::is_same_v<T, wire::Note>) {
          // Virtual time: the first client to ask for device work or time owns the clock until it
          // leaves (or stops asking: expire_owner). Whatever its time field says. (hil exec's notes
          // on the program it watches are not the program's time: they neither need nor take it.)
          if (virtual_ && !watch_note(body)) {
            if (auto refused = check_timed(body.time_ns, client))
              return wire::Frame{request.seq, std::move(*refused)};
            clock_owner_ = client;
            owner_seen_ = std::chrono::steady_clock::now();
          }
        }
        if constexpr (std::is_same_v<T, wire::Hello>) {
          // One controller at a time on a virtual clock (WIRE.md): a second one is told at once.
          if (virtual_ && clock_owner_ && *clock_owner_ != client)
            return wire::Frame{request.seq, wire::ErrorReply{EBUSY, kClockTaken}};
        }
        if constexpr (std::is_same_v<T, wire::Hello>) {
          return wire::Frame{request.seq, hello()};
        } else if constexpr (std::is_same_v<T, wire::I2cTransfer>) {
          world_->advance_to(request_time(body.time_ns));
          if (!world_->has_bus(body.bus))
            return wire::Frame{
                request.seq, wire::ErrorReply{ENODEV, fmt::format("no emulated bus {}", body.bus)}};
          std::vector<protocol::I2cMessage>& messages = body.messages;  // served in place
          if (!messages.empty()) {
            const auto& m = messages.front();
            const int reg = !m.is_read() && !m.data.empty() ? m.data[0] : -1;
            const std::uint64_t key = (std::uint64_t{body.bus} << 40) |
                                      (std::uint64_t{m.address} << 24) |
                                      (std::uint64_t(reg + 1) << 8) | (m.is_read() ? 1u : 0u);
            pacing_.note(key, world_->now(), [&] {
              return reg >= 0
                         ? fmt::format("I2C bus {} address 0x{:02x} register 0x{:02x}", body.bus,
                                       m.address, reg)
                         : fmt::format("I2C bus {} address 0x{:02x} read", body.bus, m.address);
            });
          }
          ++i2c_requests_;
          const CallDelay late = loop_faults(body.after_wait != 0);
          const TransferResult r = world_->transfer(body.bus, messages);
          const std::uint64_t bus_ns = world_->bus(body.bus).bit_time_ns(r.bits);
          record_transfer(body.bus, messages, r);
          // An injected delay holds the reply (the caller blocks) with or without bus timing.
          wire::I2cReply reply{r.status,
                               bus_ns,
                               (options_.bus_timing ? bus_ns : 0) + r.delay_ns +
                                   static_cast<std::uint64_t>(late.before_ns + late.after_ns),
                               {}};
          if (r.status == protocol::I2cStatus::kOk) {
            for (auto& m : messages)
              if (m.is_read()) reply.read_data.push_back(std::move(m.data));
          }
          return wire::Frame{request.seq, std::move(reply)};
        } else if constexpr (std::is_same_v<T, wire::DaqRequest>) {
          world_->advance_to(request_time(body.time_ns));
          const std::uint64_t first =
              body.channels.empty()
                  ? 0
                  : (std::uint64_t(body.channels[0].kind) << 8) | body.channels[0].index;
          const std::uint64_t key = (std::uint64_t{1} << 63) | (std::uint64_t(body.op) << 48) |
                                    (first << 32) |
                                    (std::hash<std::string>{}(body.board) & 0xFFFFFFFFull);
          if (world_->daq_board(body.board) != nullptr)
            pacing_.note(key, world_->now(), [&] {
              static constexpr const char* kOps[] = {
                  "?",           "sample", "write",      "arm counter", "disarm counter",
                  "start clock", "fetch",  "stop clock", "reset",       "set DIO"};
              const auto op = static_cast<std::size_t>(body.op);
              std::string what = fmt::format("DAQ {} {}", body.board.substr(0, 64),
                                             op < std::size(kOps) ? kOps[op] : "?");
              if (!body.channels.empty())
                what += fmt::format(" {}{}", protocol::daq::prefix(body.channels[0].kind),
                                    body.channels[0].index);
              return what;
            });
          ++daq_requests_;
          const CallDelay late = loop_faults(body.after_wait != 0);
          wire::DaqReply reply = serve_daq(*world_, body, client);
          reply.hold_ns = static_cast<std::uint64_t>(late.before_ns + late.after_ns);
          if (reply.status != 0 && world_->daq_board(body.board) != nullptr) {
            note_failure(body.board, "daq_error", static_cast<std::uint32_t>(reply.status),
                         fmt::format("DAQmx error {} ({})", reply.status, reply.message));
          } else if (reply.status != 0) {
            ++failure_totals_[fmt::format("DAQmx error {} (no such board)", reply.status)];
          }
          return wire::Frame{request.seq, std::move(reply)};
        } else if constexpr (std::is_same_v<T, wire::Sync>) {
          world_->advance_to(request_time(body.time_ns));
          return wire::Frame{request.seq,
                             wire::SyncReply{static_cast<std::uint64_t>(world_->now().count())}};
        } else if constexpr (std::is_same_v<T, wire::Note>) {
          if (std::find(kBridgeEventKinds.begin(), kBridgeEventKinds.end(), body.kind) ==
              kBridgeEventKinds.end())
            return wire::Frame{request.seq, wire::ErrorReply{EINVAL, "a note of an unknown kind"}};
          if (!watch_note(body)) world_->advance_to(request_time(body.time_ns));
          std::string detail = std::move(body.detail);
          if (body.kind == "client_exit" || body.kind == "client_start") {
            auto text = describe_client(detail, body.kind == "client_exit");
            if (!text) return wire::Frame{request.seq, wire::ErrorReply{EINVAL, kBadClientExit}};
            detail = std::move(*text);
          } else if (body.kind == "refused" && first_refusal_.empty()) {
            first_refusal_ = detail;
          }
          ++note_totals_[body.kind];
          world_->emit("bridge", body.kind, std::move(detail));
          return wire::Frame{request.seq,
                             wire::SyncReply{static_cast<std::uint64_t>(world_->now().count())}};
        } else if constexpr (std::is_same_v<T, wire::Ping>) {
          return wire::Frame{request.seq, wire::Pong{body.payload}};
        } else {
          return std::nullopt;  // a reply-type frame from a client
        }
      },
      request.body);
}

std::optional<std::string> Engine::describe_client(const std::string& detail, bool end) {
  const nlohmann::json j = nlohmann::json::parse(detail, nullptr, false);
  if (!j.is_object() || !j.contains("pid") || !j["pid"].is_number_unsigned() ||
      !j.contains("program") || !j["program"].is_string())
    return std::nullopt;
  const std::string program = printable(j["program"].get<std::string>(), 200);
  const auto pid = j["pid"].get<std::uint64_t>();
  if (!end) return fmt::format("{} (pid {}) started", program, pid);
  const bool exited = j.contains("exit_code") && j["exit_code"].is_number_integer();
  const bool killed = j.contains("signal") && j["signal"].is_string();
  if (exited == killed) return std::nullopt;
  nlohmann::json entry{{"pid", pid}, {"program", program}, {"t_s", seconds(world_->now())}};
  std::string how;
  if (exited) {
    entry["exit_code"] = j["exit_code"].get<std::int64_t>();
    how = fmt::format("exited with status {}", j["exit_code"].get<std::int64_t>());
  } else {
    entry["signal"] = printable(j["signal"].get<std::string>(), 16);
    how = "was killed by " + entry["signal"].get<std::string>();
  }
  if (client_exits_.size() < kMaxClientExits) client_exits_.push_back(entry);
  return fmt::format("{} (pid {}) {}", program, pid, how);
}

nlohmann::json Engine::summary(const nlohmann::json& extra) const {
  nlohmann::json out = recorder_ ? recorder_->summary(extra) : extra;
  out["time_mode"] = virtual_ ? "virtual" : "wall";
  if (virtual_) {
    out["virtual_time"] = {{"cpu_time", scenario_.cpu_time},
                           {"cpu_scale", scenario_.cpu_scale},
                           {"call_cost_us", static_cast<double>(scenario_.call_cost_ns) * 1e-3},
                           {"epoch_utc_ns", scenario_.epoch_ns}};
  }
  out["pacing"] = pacing_.summary();
  if (const FaultInjector* f = world_->faults()) {
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t i = 0; i < f->size(); ++i) {
      const FaultSpec& s = f->spec(i);
      const FaultCount& c = f->count(i);
      nlohmann::json j{{"name", s.name},
                       {"target", s.target},
                       {"kind", s.kind_name},
                       {"optional", s.optional},
                       {"applied", c.applied},
                       {"from_s", s.from_s},
                       {"for_s", s.for_s < 1e299 ? nlohmann::json(s.for_s) : nlohmann::json()}};
      if (c.applied > 0) {
        j["first_s"] = seconds(c.first);
        j["last_s"] = seconds(c.last);
      }
      if (!s.after_event.empty()) {
        j["after_event"] = s.after_event;
        j["opened_s"] =
            c.opened.count() >= 0 ? nlohmann::json(seconds(c.opened)) : nlohmann::json();
      }
      list.push_back(std::move(j));
    }
    out["faults"] = {{"seed", scenario_.fault_seed}, {"declared", std::move(list)}};
    if (const auto r = f->replay_status())
      out["faults"]["replay"] = {
          {"file", r->file},
          {"lines", r->lines},
          {"matched", r->matched},
          {"diverged", r->diverged.empty() ? nlohmann::json() : nlohmann::json(r->diverged)}};
  }
  out["failures"] = failure_totals_;
  out["requests"] = {{"i2c", i2c_requests_}, {"daq", daq_requests_}};
  out["bridge_notes"] = note_totals_;
  if (!first_refusal_.empty()) out["refused"] = first_refusal_;
  out["client_exits"] = client_exits_;
  out["files"] = files();
  if (const std::string e = write_error(); !e.empty()) out["write_error"] = e;
  return out;
}

}  // namespace hil::emulator
