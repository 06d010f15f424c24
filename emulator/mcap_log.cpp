// SPDX-License-Identifier: MIT
#include "emulator/mcap_log.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "emulator/world.hpp"

namespace hil::emulator {

namespace {

/// A JSON Schema object with `t` (engine time, s) and the given properties.
std::string object_schema(std::string_view title, const nlohmann::json& properties) {
  nlohmann::json p = properties;
  p["t"] = {{"type", "number"}, {"description", "engine time, s"}};
  return nlohmann::json{{"title", title}, {"type", "object"}, {"properties", p}}.dump();
}

/// `s` as a JSON string (RFC 8259 §7: quote, backslash and control characters escaped).
void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char c : s) {
    const auto b = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (b < 0x20) {
      fmt::format_to(std::back_inserter(out), "\\u{:04x}", b);
    } else {
      out += c;
    }
  }
  out += '"';
}
/// Engine time in seconds with every nanosecond: the message's log time exactly.
void append_seconds(std::string& out, std::int64_t t_ns) {
  fmt::format_to(std::back_inserter(out), "{}.{:09d}", t_ns / 1'000'000'000, t_ns % 1'000'000'000);
}
std::string seconds_text(std::int64_t t_ns) {
  std::string out;
  append_seconds(out, t_ns);
  return out;
}

std::string json_string(std::string_view s) {
  std::string out;
  append_json_string(out, s);
  return out;
}

}  // namespace

std::uint16_t McapLog::add_topic(const std::string& topic, const std::string& schema_name,
                                 const std::string& schema) {
  const std::uint16_t id =
      writer_ ? writer_->add_channel(writer_->add_schema(schema_name, "jsonschema", schema), topic,
                                     "json")
              : next_channel_++;  // as the file's: 0, 1, …
  if (feed_) feed_->channel(id, topic, schema_name, schema);
  return id;
}

void McapLog::send(std::uint16_t channel, std::int64_t t_ns, std::string_view payload) {
  const std::uint64_t log_ns = epoch_ns_ + static_cast<std::uint64_t>(t_ns);
  if (writer_) writer_->message(channel, log_ns, payload);
  if (feed_) feed_->message(channel, log_ns, payload);
  ++messages_;
}

McapLog::McapLog(const std::optional<std::filesystem::path>& path, const World& world,
                 const std::vector<std::string>& columns, std::uint64_t epoch_ns, TopicFeed* feed)
    : feed_(feed), epoch_ns_(epoch_ns) {
  const Scenario& s = world.scenario();
  if (path) {
    file_.emplace(*path);
    writer_ = std::make_unique<protocol::mcap::Writer>(
        [this](std::string_view bytes) { file_->append(bytes, last_s_); }, "", "hil-bridge");
    writer_->add_metadata(
        "hil-bridge",
        {{"scenario", s.name}, {"epoch_ns", std::to_string(epoch_ns)}, {"time_mode", s.time_mode}});
  }
  // One topic per signal group ("x.tilt_rad" -> /plant/state, key tilt_rad), in the order
  // the trace's columns first name them.
  std::map<std::string, std::size_t> group_of;
  std::vector<std::string> names;
  std::vector<nlohmann::json> properties;
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const std::string& name = columns[i];
    const std::size_t dot = name.find('.');
    const std::string group = dot == std::string::npos ? name : name.substr(0, dot);
    const std::string key = dot == std::string::npos ? name : name.substr(dot + 1);
    const auto [it, fresh] = group_of.emplace(group, groups_.size());
    if (fresh) {
      groups_.emplace_back();
      names.push_back(group);
      properties.emplace_back(nlohmann::json::object());
    }
    groups_[it->second].columns.emplace_back(i, json_string(key) + ":");
    properties[it->second][key] = {{"type", {"number", "null"}}};
  }
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    // The plant's state x, inputs u and outputs y (the trace's prefixes), and each device's ports.
    const std::string& n = names[g];
    const std::string path = n == "x"   ? "plant/state"
                             : n == "u" ? "plant/input"
                             : n == "y" ? "plant/output"
                                        : "device/" + n;
    std::string title = "hil." + path;
    std::replace(title.begin(), title.end(), '/', '.');
    groups_[g].channel = add_topic("/" + path, title, object_schema(title, properties[g]));
  }
  const nlohmann::json bus_properties{
      {"bus", {{"type", "integer"}}},
      {"address", {{"type", "integer"}, {"description", "7-bit"}}},
      {"device", {{"type", "string"}}},
      {"direction", {{"type", "string"}, {"enum", {"read", "write"}}}},
      {"data", {{"type", "string"}, {"description", "the bytes on the wire, hex digits"}}},
      {"text", {{"type", "string"}, {"description", "registers and values (hil pcap decode)"}}},
      {"comment", {{"type", "string"}, {"description", "what failed, if it did"}}}};
  bus_channel_ =
      add_topic("/bus", "hil.bus_message", object_schema("hil.bus_message", bus_properties));
  const nlohmann::json event_properties{{"source", {{"type", "string"}}},
                                        {"kind", {{"type", "string"}}},
                                        {"detail", {{"type", "string"}}}};
  events_channel_ = add_topic("/events", "hil.event", object_schema("hil.event", event_properties));
  const nlohmann::json fault_properties{
      {"seq", {{"type", "integer"}}},   {"fault", {{"type", "string"}}},
      {"target", {{"type", "string"}}}, {"kind", {{"type", "string"}}},
      {"effect", {{"type", "string"}}}, {"value", {{"type", {"number", "null"}}}},
      {"bits", {{"type", "string"}}}};
  faults_channel_ = add_topic("/faults", "hil.fault", object_schema("hil.fault", fault_properties));
  const nlohmann::json loop_properties{
      {"period_ms", {{"type", "number"}, {"description", "to the loop request's next repeat"}}},
      {"late", {{"type", "boolean"}}},
      {"request", {{"type", "string"}, {"description", "the request the loop repeats"}}}};
  loop_channel_ = add_topic("/loop", "hil.loop", object_schema("hil.loop", loop_properties));
  decoder_.emplace(bus_devices(s));
}

McapLog::~McapLog() { finish(); }

void McapLog::declare(const World& world, const std::vector<std::string>& columns,
                      TopicFeed& feed) {
  McapLog log(std::nullopt, world, columns, 0, &feed);
  log.feed_ = nullptr;  // the topics only: the run is not over
}

void McapLog::loop(std::string_view request, const std::vector<std::int64_t>& times_ns,
                   double late_factor) {
  if (finished_ || times_ns.size() < 2) return;
  std::vector<double> periods;
  for (std::size_t i = 1; i < times_ns.size(); ++i)
    periods.push_back(static_cast<double>(times_ns[i] - times_ns[i - 1]) * 1e-6);
  std::vector<double> sorted = periods;
  std::sort(sorted.begin(), sorted.end());
  // The median as PacingStats::summary() takes it (the nearest rank).
  const double median =
      sorted[static_cast<std::size_t>(std::llround(0.5 * static_cast<double>(sorted.size() - 1)))];
  const std::string what = json_string(request);
  for (std::size_t i = 0; i < periods.size(); ++i) {
    const double t = static_cast<double>(times_ns[i]) * 1e-9;
    last_s_ = std::max(last_s_, t);
    message_ =
        fmt::format("{{\"t\":{},\"period_ms\":{:.9g},\"late\":{},\"request\":{}}}",
                    seconds_text(times_ns[i]), periods[i], periods[i] > late_factor * median, what);
    send(loop_channel_, times_ns[i], message_);
  }
}

void McapLog::finish() {
  if (finished_) return;
  finished_ = true;
  if (writer_) writer_->finish();
  if (file_) file_->flush();
  if (feed_) feed_->finished();
}

void McapLog::row(std::int64_t t_ns, std::span<const double> values,
                  std::span<const std::string_view> text) {
  if (finished_) return;
  last_s_ = static_cast<double>(t_ns) * 1e-9;
  time_ = "{\"t\":";
  append_seconds(time_, t_ns);
  for (const Group& g : groups_) {
    message_ = time_;
    for (const auto& [index, key] : g.columns) {
      message_ += ',';
      message_ += key;
      if (std::isfinite(values[index]))
        message_ += text[index];  // trace.csv's digits
      else
        message_ += "null";  // JSON has no NaN or infinity
    }
    message_ += '}';
    send(g.channel, t_ns, message_);
  }
  if (feed_) feed_->time(epoch_ns_ + static_cast<std::uint64_t>(t_ns));
}

void McapLog::bus_message(std::int64_t t_ns, std::uint8_t bus, const protocol::I2cMessage& m,
                          std::size_t data_bytes, std::string_view comment) {
  if (finished_) return;
  last_s_ = static_cast<double>(t_ns) * 1e-9;
  const std::size_t n = std::min(data_bytes, m.data.size());
  const std::span<const std::uint8_t> data(m.data.data(), n);
  const auto address = static_cast<std::uint8_t>(m.address & 0x7F);
  const std::string text = decoder_->decode(bus, m.flags, address, data, comment);
  const std::string_view device = decoder_->part(bus, m.flags, address);  // "" for none
  message_ = "{\"t\":";
  append_seconds(message_, t_ns);
  fmt::format_to(std::back_inserter(message_), ",\"bus\":{},\"address\":{},\"device\":", bus,
                 address);
  append_json_string(message_, device);
  message_ +=
      m.is_read() ? ",\"direction\":\"read\",\"data\":\"" : ",\"direction\":\"write\",\"data\":\"";
  static constexpr std::string_view kHex = "0123456789abcdef";
  for (std::size_t i = 0; i < n; ++i) {  // as Wireshark's data.data: hex digits, no spaces
    message_ += kHex[m.data[i] >> 4];
    message_ += kHex[m.data[i] & 0xF];
  }
  message_ += "\",\"text\":";
  append_json_string(message_, text);
  if (!comment.empty()) {
    message_ += ",\"comment\":";
    append_json_string(message_, comment);
  }
  message_ += '}';
  send(bus_channel_, t_ns, message_);
}

void McapLog::event(std::int64_t t_ns, std::string_view json) {
  if (finished_) return;
  last_s_ = std::max(last_s_, static_cast<double>(t_ns) * 1e-9);
  send(events_channel_, t_ns, json);
}

void McapLog::fault(std::int64_t t_ns, std::string_view json) {
  if (finished_) return;
  last_s_ = std::max(last_s_, static_cast<double>(t_ns) * 1e-9);
  send(faults_channel_, t_ns, json);
}

}  // namespace hil::emulator
